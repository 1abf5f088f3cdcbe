#include "core/render/render.h"

#include <gtest/gtest.h>

namespace dtracer {
namespace {

RenderParams frame_of(uint32_t spp) {
  RenderParams p;
  p.spp = spp;
  p.seed = 7;
  return p;
}

// Runs of a quarter of spp, rounded down to a power of two that divides it,
// for frames of exactly spp samples a pixel.
TEST(SampleSequence, AFixedFrameShufflesWithinQuartersOfItsSamples) {
  EXPECT_EQ(sample_sequence(frame_of(1)).shuffle_bits, 0u);
  EXPECT_EQ(sample_sequence(frame_of(4)).shuffle_bits, 0u);
  EXPECT_EQ(sample_sequence(frame_of(16)).shuffle_bits, 2u);
  EXPECT_EQ(sample_sequence(frame_of(64)).shuffle_bits, 4u);
  EXPECT_EQ(sample_sequence(frame_of(256)).shuffle_bits, 6u);
  EXPECT_EQ(sample_sequence(frame_of(100)).shuffle_bits, 2u);  // 4 divides 100, 16 does not
  EXPECT_EQ(sample_sequence(frame_of(96)).shuffle_bits, 4u);   // a quarter of 64, and 16 divides 96
  EXPECT_EQ(sample_sequence(frame_of(33)).shuffle_bits, 0u);
  EXPECT_EQ(sample_sequence(frame_of(64)).seed, 7u);
}

// Frames whose pixels may stop anywhere keep Burley's order, every prefix a net.
TEST(SampleSequence, AdaptiveAndTimeLimitedFramesKeepBurleysOrder) {
  RenderParams adaptive = frame_of(256);
  adaptive.pilot = PilotMethod::kInterval;
  EXPECT_EQ(sample_sequence(adaptive).shuffle_bits, 0u);
  RenderParams timed = frame_of(256);
  timed.time_limit = 2.0;
  EXPECT_EQ(sample_sequence(timed).shuffle_bits, 0u);
}

}  // namespace
}  // namespace dtracer
