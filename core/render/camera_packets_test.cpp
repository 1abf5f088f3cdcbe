#include "core/render/camera_packets.h"

#include <gtest/gtest.h>

#include <bit>
#include <vector>

namespace dtracer {
namespace {

// What each lane held when the packets were made one sample at a time: the
// sample's sampler after its camera pair, and the normalized direction.
struct ScalarSample {
  PixelSampler sampler;
  glm::vec3 direction;
};

ScalarSample scalar_sample(const SampleSequence& sequence, const CameraRays& camera, uint32_t x,
                           uint32_t y, uint32_t s) {
  ScalarSample out{PixelSampler(sequence, x, y, s), {}};
  const glm::vec2 jitter = out.sampler.uniform2();
  out.direction = glm::normalize(
      camera.direction(static_cast<float>(x) + jitter.x, static_cast<float>(y) + jitter.y));
  return out;
}

void expect_same_bits(const glm::vec3& a, const glm::vec3& b, const char* what) {
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(std::bit_cast<uint32_t>(a[c]), std::bit_cast<uint32_t>(b[c]))
        << what << " axis " << c;
  }
}

// Packets built eight lanes at once carry, lane by lane, the same bits as
// the scalar code: directions, and samplers that go on to draw the same
// numbers (stratified and independent draws). Work with partial packets,
// several samples per pixel and blocks off the frame's corner.
TEST(CameraPackets, EightLanesAtOnceMatchTheScalarSamplesBitForBit) {
  CameraView view;
  view.position = {1.0f, -7.0f, 2.5f};
  view.target = {0.2f, 0.3f, 0.4f};
  view.vertical_fov_degrees = 38.0f;
  const CameraRays camera(view, 640, 480);
  const Block block{.x = 96, .y = 200, .width = 13, .height = 9};
  std::vector<PixelSamples> work;
  for (uint32_t p = 0; p < block.width * block.height; ++p) work.push_back({p, p % 5, 1 + p % 3});
  for (const SampleSequence sequence :
       {SampleSequence(0), SampleSequence(0x1234567890abcdefull, 2)}) {
    size_t visited = 0, samples = 0;
    for (const PixelSamples& item : work) samples += item.count;
    for_each_camera_packet(block, work, sequence, camera, [&](const CameraPacket& packet) {
      ASSERT_GT(packet.count, 0);
      for (int lane = 0; lane < packet.count; ++lane, ++visited) {
        const uint32_t x = block.x + packet.pixel[lane] % block.width;
        const uint32_t y = block.y + packet.pixel[lane] / block.width;
        ScalarSample expected = scalar_sample(sequence, camera, x, y, packet.sample[lane]);
        expect_same_bits(packet.direction[lane], expected.direction, "direction");
        PixelSampler got = packet.sampler[lane];
        for (uint32_t draw = 0; draw < PixelSampler::kStratifiedDraws + 2; ++draw) {
          const glm::vec2 a = got.uniform2(), b = expected.sampler.uniform2();
          ASSERT_EQ(std::bit_cast<uint64_t>(a), std::bit_cast<uint64_t>(b)) << "draw " << draw;
          ASSERT_EQ(got.uniform(), expected.sampler.uniform()) << "draw " << draw;
        }
      }
    });
    EXPECT_EQ(visited, samples);
  }
}

}  // namespace
}  // namespace dtracer
