// Path tracing (thesis §3.4, §4.4, §5.4): modified Phong with importance
// sampling, next-event estimation at each diffuse/glossy hit (to every light,
// or to one picked by power when there are many), Russian roulette
// (Roulette), B scattering events.
// An area light is found both ways, by its shadow ray and by the diffuse or
// glossy ray that happens to hit it; multiple importance sampling (power
// heuristic, each Phong part against the light separately) weighs the two,
// so a small light in a sharp lobe is found by the lobe, a large one by
// its shadow ray, and each is counted once in expectation.
// Eight paths advance together so every ray is traced in an Embree packet.
#pragma once

#include <limits>
#include <vector>

#include "core/frame/render_params.h"
#include "core/render/area_lights.h"
#include "core/render/camera_packets.h"
#include "core/render/light_selection.h"
#include "core/render/phong.h"
#include "core/render/ray_packet.h"
#include "core/render/surface.h"
#include "core/render/trace_scene.h"
#include "core/scene/scene.h"

namespace dtracer {

class PathTracer {
 public:
  // Roulette::kThroughput lets a path survive its first five events for sure
  // (Mitsuba's rr_depth too): measured on cornell, furnace and glossy at
  // B = 5, killing paths earlier saves less time than it adds variance
  // (docs/accuracy.md, "Roulette").
  static constexpr uint32_t kRouletteStart = 5;

  PathTracer(const Scene& scene, const TraceScene& trace, uint32_t bounces, Roulette roulette,
             TraceStats& stats);

  // Adds each camera sample's radiance estimate to radiance[lane].
  void trace(const CameraPacket& packet, PacketRadiance& radiance) const;

  // One camera sample's path, advanced a scattering event at a time.
  struct Path {
    glm::vec3 origin{0.0f};
    glm::vec3 direction{0.0f};  // unit
    glm::vec3 throughput{1.0f};
    uint32_t scatterings = 0;  // events so far: the camera ray has had none
    // The density (event probability x direction pdf) with which the last
    // event chose `direction`, for weighing an emitter it hits against that
    // emitter's shadow ray. Infinite where no shadow ray competes (camera,
    // mirror and transmission rays; a ray through the surface): full weight.
    float scatter_pdf = std::numeric_limits<float>::infinity();
    // The hit the last event happened at (point and shading normal), where a
    // light picked among many was picked: its probability enters the MIS weight.
    glm::vec3 last_point{0.0f};
    glm::vec3 last_normal{0.0f};
    bool active = false;
    PixelSampler sampler;
  };
  // Where the packet's active paths landed on scattering surfaces.
  struct Hits {
    SurfaceHit hit[kPacketWidth];
    EventWeights weights[kPacketWidth];
    EventProbabilities probabilities[kPacketWidth];
    bool on_surface[kPacketWidth] = {};
  };

 private:
  EventProbabilities probabilities(const Path& path, const EventWeights& weights) const;
  bool intersect(Path* paths, bool coherent, Hits& hits, PacketRadiance& radiance) const;
  void add_direct_light(Path* paths, const Hits& hits, PacketRadiance& radiance) const;
  void sample_area_light(const Path& path, const Hits& hits, int lane, uint32_t light, glm::vec2 u,
                         float selected, RayPacket8& shadow, glm::vec3* contribution) const;
  void sample_point_light(const Path& path, const Hits& hits, int lane, const PointLight& light,
                          float selected, RayPacket8& shadow, glm::vec3* contribution) const;
  bool takes_direct_light(const Path& path, const Hits& hits, int lane) const;
  float emission_weight(const Path& path, const SurfaceHit& light_hit) const;
  glm::vec3 light_sample_brdf(const Path& path, const Hits& hits, int lane, const glm::vec3& wi,
                              float light_pdf) const;
  void add_unblocked(RayPacket8& shadow, const glm::vec3* contribution,
                     PacketRadiance& radiance) const;
  void scatter(Path& path, const SurfaceHit& hit, const EventWeights& weights,
               const EventProbabilities& probabilities) const;

  const Scene& scene_;
  const TraceScene& trace_;
  const AreaLights& lights_;
  const LightSelection& selection_;
  uint32_t bounces_;
  Roulette roulette_;
  TraceStats& stats_;
};

}  // namespace dtracer
