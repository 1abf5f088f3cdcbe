#include "core/sampling/rng.h"

#include <gtest/gtest.h>

namespace dtracer {
namespace {

TEST(SampleRng, ReplaysTheSameSample) {
  SampleRng a(7, 10, 20, 3), b(7, 10, 20, 3);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.uniform(), b.uniform());
}

TEST(SampleRng, DiffersAcrossPixelsSamplesAndSeeds) {
  const float base = SampleRng(7, 10, 20, 3).uniform();
  EXPECT_NE(base, SampleRng(7, 11, 20, 3).uniform());
  EXPECT_NE(base, SampleRng(7, 10, 21, 3).uniform());
  EXPECT_NE(base, SampleRng(7, 10, 20, 4).uniform());
  EXPECT_NE(base, SampleRng(8, 10, 20, 3).uniform());
}

TEST(SampleRng, StaysInUnitInterval) {
  SampleRng rng(1, 2, 3, 4);
  double sum = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const float u = rng.uniform();
    ASSERT_GE(u, 0.0f);
    ASSERT_LT(u, 1.0f);
    sum += u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
}

}  // namespace
}  // namespace dtracer
