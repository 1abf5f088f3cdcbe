#include "core/render/camera_packets.h"

#include "core/sampling/simd.h"

namespace dtracer {

// In vectors, with the operations of the scalar code in its order (float of
// the pixel plus its jitter, CameraRays::direction, glm::normalize), so each
// lane has the bits one sample at a time gave. Lanes past `count` hold the
// previous packet's (or zero) coordinates: computed and ignored.
void aim_camera_packet(CameraPacket& packet, const SampleSequence& sequence,
                       const CameraRays& camera, const PixelSampler::Batch<uint32_t>& x,
                       const PixelSampler::Batch<uint32_t>& y) {
  using namespace simd;
  alignas(simd::kVectorBytes) PixelSampler::Batch<float> jitter_x, jitter_y;
  PixelSampler::first_pairs(sequence, x, y, packet.sample, packet.sampler, jitter_x, jitter_y);
  const DI di;
  const Floats image_x =
      hn::ConvertTo(DF(), hn::BitCast(di, hn::LoadU(DU(), x.data()))) + load(jitter_x.data());
  const Floats image_y =
      hn::ConvertTo(DF(), hn::BitCast(di, hn::LoadU(DU(), y.data()))) + load(jitter_y.data());
  const CameraRays::Basis& b = camera.basis();
  const V3 direction = (splat(b.forward) + (image_x - splat(b.half_width)) * splat(b.right_step)) +
                       (image_y - splat(b.half_height)) * splat(b.down_step);
  store3(normalize(direction), packet.direction);
}

}  // namespace dtracer
