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

class WhittedIntegrator {
 public:
  WhittedIntegrator(const Scene& scene, const TraceScene& trace, uint32_t depth,
                    TraceStats& stats);
  ~WhittedIntegrator();

  // Adds each camera sample's radiance to radiance[lane].
  void trace(const CameraPacket& packet, PacketRadiance& radiance);

  // Up to kPacketWidth rays of one depth, each in the lane of the camera sample it
  // adds to, in structure-of-arrays form (whitted.cpp): every step past the
  // ray casts is done for all lanes at once in the kernel's vectors.
  struct Rays;
  struct Radiance;

 private:
  void trace_packet(const Rays& rays, Radiance& radiance);
  void push(const Rays& rays);

  const Scene& scene_;
  const TraceScene& trace_;
  uint32_t depth_limit_;
  TraceStats& stats_;
  // Depth-first stack of pending packets, sized before rendering: each traced
  // packet pushes at most two children (mirror, refraction) and is popped
  // first, so at most one sibling per depth waits: D + 2 entries suffice.
  std::vector<Rays> stack_;
  size_t stack_size_ = 0;
};

}  // namespace dtracer
