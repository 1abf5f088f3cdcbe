#include "core/adaptive/allocation.h"

#include <gtest/gtest.h>

#include <random>

namespace dtracer {
namespace {

using Pixels = std::vector<AllocationPixel>;

TEST(Allocation, SamplesGoInProportionToTheDeviation) {
  // n = lambda * s: 100 and 300 samples spend the 400 rays.
  const Pixels pixels = {{1.0, 1.0, 0, 1000}, {3.0, 1.0, 0, 1000}};
  EXPECT_EQ(allocate_samples(pixels, 400.0), (std::vector<uint32_t>{100, 300}));
}

TEST(Allocation, ACostlierPixelTakesFewerSamplesByTheRootOfItsCost) {
  // Equal deviations, costs 1 and 4: n ~ s / sqrt(c) = 2 : 1, and
  // 1 * 2 lambda + 4 * lambda = 600 rays gives lambda = 100.
  const Pixels pixels = {{2.0, 1.0, 0, 1000}, {2.0, 4.0, 0, 1000}};
  EXPECT_EQ(allocate_samples(pixels, 600.0), (std::vector<uint32_t>{200, 100}));
}

TEST(Allocation, APixelAboveItsShareWaitsWhileTheOthersCatchUp) {
  // Equal deviations, 50 samples against none: the 50 rays all go to the
  // second pixel, which reaches the first.
  const Pixels pixels = {{1.0, 1.0, 50, 1000}, {1.0, 1.0, 0, 1000}};
  EXPECT_EQ(allocate_samples(pixels, 50.0), (std::vector<uint32_t>{0, 50}));
  // With 150 rays both rise to 100.
  EXPECT_EQ(allocate_samples(pixels, 150.0), (std::vector<uint32_t>{50, 100}));
}

TEST(Allocation, NoPixelPassesItsCap) {
  // 10 times the deviation, but a cap of 20: what the second pixel cannot
  // take goes to the first, up to its own cap; the rays left over stay unspent.
  const Pixels pixels = {{1.0, 1.0, 0, 20}, {10.0, 1.0, 0, 20}};
  EXPECT_EQ(allocate_samples(pixels, 30.0), (std::vector<uint32_t>{10, 20}));
  EXPECT_EQ(allocate_samples(pixels, 100.0), (std::vector<uint32_t>{20, 20}));
  const Pixels full = {{1.0, 1.0, 20, 20}};
  EXPECT_EQ(allocate_samples(full, 100.0), (std::vector<uint32_t>{0}));
}

TEST(Allocation, APixelWithoutDeviationTakesNothing) {
  const Pixels pixels = {{0.0, 1.0, 16, 256}, {0.5, 1.0, 16, 256}};
  EXPECT_EQ(allocate_samples(pixels, 10.0), (std::vector<uint32_t>{0, 10}));
  const Pixels flat = {{0.0, 1.0, 16, 256}, {0.0, 2.0, 16, 256}};
  EXPECT_EQ(allocate_samples(flat, 1000.0), (std::vector<uint32_t>{0, 0}));
}

TEST(Allocation, NoRaysNoSamples) {
  const Pixels pixels = {{1.0, 1.0, 0, 100}};
  EXPECT_EQ(allocate_samples(pixels, 0.0), (std::vector<uint32_t>{0}));
  EXPECT_EQ(allocate_samples(pixels, -5.0), (std::vector<uint32_t>{0}));
  EXPECT_TRUE(allocate_samples(Pixels{}, 100.0).empty());
}

// Many pixels: the rays are spent to within the rounding of each share, and
// the counts reached are proportional to s / sqrt(c) wherever no cap or
// earlier count holds a pixel.
TEST(Allocation, SpendsTheRaysAndLevelsTheRatios) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> deviation(0.1, 2.0), cost(1.0, 6.0);
  Pixels pixels(500);
  for (AllocationPixel& p : pixels) p = {deviation(rng), cost(rng), 4, 100000};
  const double rays = 2e6;
  const std::vector<uint32_t> next = allocate_samples(pixels, rays);
  double spent = 0.0, rounding = 0.0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    spent += pixels[i].cost * next[i];
    rounding += 0.5 * pixels[i].cost;
  }
  EXPECT_NEAR(spent, rays, rounding);
  const auto ratio = [&](size_t i) {
    return (pixels[i].count + next[i]) * std::sqrt(pixels[i].cost) / pixels[i].deviation;
  };
  for (size_t i = 1; i < pixels.size(); ++i) EXPECT_NEAR(ratio(i) / ratio(0), 1.0, 0.05) << i;
}

}  // namespace
}  // namespace dtracer
