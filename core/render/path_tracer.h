// Path tracing (thesis §3.4, §4.4, §5.4): modified Phong with importance
// sampling, next-event estimation at each diffuse/glossy hit (to every light,
// or to one picked by power when there are many), Russian roulette
// (Roulette), B scattering events.
// An area light is found both ways, by its shadow ray and by the diffuse or
// glossy ray that happens to hit it; multiple importance sampling (power
// heuristic, each Phong part against the light separately) weighs the two,
// so a small light in a sharp lobe is found by the lobe, a large one by
// its shadow ray, and each is counted once in expectation.
// A packet's paths (kPacketWidth) advance together so every ray is traced
// in an Embree packet.
#pragma once

#include <cstdint>

#include "core/frame/render_params.h"
#include "core/render/area_lights.h"
#include "core/render/camera_packets.h"
#include "core/render/light_selection.h"
#include "core/render/ray_packet.h"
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

  // The packet's paths and where they stand, in structure-of-arrays
  // form (path_tracer.cpp): every step past the ray casts is done for all
  // lanes at once in the kernel's vectors (core/sampling/simd.h).
  struct Paths;
  struct Hits;
  struct LightSamples;
  struct EventPair;

 private:
  bool intersect(Paths& paths, bool coherent, Hits& hits) const;
  void add_direct_light(Paths& paths, const Hits& hits, EventPair& event) const;
  void add_light_samples(Paths& paths, const Hits& hits, const LightSamples& samples) const;
  void scatter(Paths& paths, const Hits& hits, const EventPair& event) const;

  const Scene& scene_;
  const TraceScene& trace_;
  const AreaLights& lights_;
  const LightSelection& selection_;
  uint32_t bounces_;
  Roulette roulette_;
  TraceStats& stats_;
};

}  // namespace dtracer
