// Whitted ray tracing (thesis §3.2, §5.3): direct Phong lighting from point
// lights with shadows at every hit, mirror and refraction branches weighted by
// the material fractions down to the depth limit.
#pragma once

#include <vector>

#include "core/frame/render_params.h"
#include "core/render/camera_packets.h"
#include "core/render/ray_packet.h"
#include "core/render/trace_scene.h"
#include "core/scene/scene.h"

namespace dtracer {

// Up to eight rays of one depth, lanes [0, count).
struct WhittedRayPacket {
  glm::vec3 origin[kPacketWidth];
  glm::vec3 direction[kPacketWidth];  // unit
  glm::vec3 weight[kPacketWidth];
  uint8_t sample_lane[kPacketWidth];  // the camera sample's lane each ray adds to
  int count = 0;
  uint32_t depth = 0;

  void add(const glm::vec3& o, const glm::vec3& d, const glm::vec3& w, int lane) {
    origin[count] = o;
    direction[count] = d;
    weight[count] = w;
    sample_lane[count] = static_cast<uint8_t>(lane);
    ++count;
  }
};

class WhittedIntegrator {
 public:
  WhittedIntegrator(const Scene& scene, const TraceScene& trace, uint32_t depth,
                    TraceStats& stats);

  // Adds each camera sample's radiance to radiance[lane].
  void trace(const CameraPacket& packet, PacketRadiance& radiance);

 private:
  void trace_packet(const WhittedRayPacket& rays, PacketRadiance& radiance);
  void push(const WhittedRayPacket& rays);

  const Scene& scene_;
  const TraceScene& trace_;
  uint32_t depth_limit_;
  TraceStats& stats_;
  // Depth-first stack of pending packets, sized before rendering: each traced
  // packet pushes at most two children (mirror, refraction) and is popped
  // first, so at most one sibling per depth waits: D + 2 entries suffice.
  std::vector<WhittedRayPacket> stack_;
  size_t stack_size_ = 0;
};

}  // namespace dtracer
