// The block loop, written once for every integrator: a block's camera
// samples (pixels row-major, samples inner), a packet (kPacketWidth: eight
// or sixteen, the kernel's lanes) at a time, as the coherent packets Embree
// traces fastest.
#pragma once

#include <array>
#include <cstdint>
#include <glm/geometric.hpp>
#include <span>

#include "core/frame/block_grid.h"
#include "core/sampling/pixel_sampler.h"
#include "core/scene/camera_ray.h"

namespace dtracer {

inline constexpr int kPacketWidth = PixelSampler::kBatch;

struct CameraPacket {
  glm::vec3 origin{0.0f};
  glm::vec3 direction[kPacketWidth];       // unit
  uint32_t pixel[kPacketWidth];            // index of the pixel within the block
  PixelSampler::Batch<uint32_t> sample{};  // the pixel's sample index
  // Each sample's numbers, past the camera's two dimensions.
  PixelSampler::Batch<PixelSampler> sampler;
  int count = 0;
};

// Which camera samples of a block pixel to take: [first, first + count).
struct PixelSamples {
  uint32_t pixel;  // index within the block, row-major
  uint32_t first;
  uint32_t count;
};

// Radiance of each lane's camera sample, filled by an integrator.
using PacketRadiance = std::array<glm::vec3, kPacketWidth>;

// Fills the packet's directions and samplers, lanes [0, count), from each
// lane's pixel (in the frame) and sample index: all lanes at once.
void aim_camera_packet(CameraPacket& packet, const SampleSequence& sequence,
                       const CameraRays& camera, const PixelSampler::Batch<uint32_t>& x,
                       const PixelSampler::Batch<uint32_t>& y);

// Each sample is uniform over its pixel's square (a box filter), from the
// sample's own sequence (dimensions 0 and 1), so it is the same whoever
// renders it; integrators draw the rest of the path from that sequence.
template <class Visit>
void for_each_camera_packet(const Block& block, std::span<const PixelSamples> work,
                            const SampleSequence& sequence, const CameraRays& camera,
                            Visit&& visit) {
  CameraPacket packet;
  packet.origin = camera.origin();
  PixelSampler::Batch<uint32_t> x{}, y{};
  for (const PixelSamples& item : work) {
    const uint32_t pixel_x = block.x + item.pixel % block.width;
    const uint32_t pixel_y = block.y + item.pixel / block.width;
    for (uint32_t s = item.first; s < item.first + item.count; ++s) {
      const int lane = packet.count++;
      x[lane] = pixel_x;
      y[lane] = pixel_y;
      packet.pixel[lane] = item.pixel;
      packet.sample[lane] = s;
      if (packet.count == kPacketWidth) {
        aim_camera_packet(packet, sequence, camera, x, y);
        visit(packet);
        packet.count = 0;
      }
    }
  }
  if (packet.count > 0) {
    aim_camera_packet(packet, sequence, camera, x, y);
    visit(packet);
  }
}

}  // namespace dtracer
