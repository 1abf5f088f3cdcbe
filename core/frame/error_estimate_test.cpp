#include "core/frame/error_estimate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace dtracer {
namespace {

PixelMoments moments_of(const std::vector<glm::vec3>& samples) {
  PixelMoments p;
  for (const glm::vec3& s : samples) p.add(s);
  return p;
}

TEST(ErrorEstimate, IndependentVarianceOfTheMeanByHand) {
  // Red 1 and 3: sample variance 2, over n = 2 -> 1; green 0 and 2 adds 2 / 2.
  const PixelMoments p = moments_of({{1, 0, 0}, {3, 2, 0}});
  EXPECT_DOUBLE_EQ(independent_variance_of_mean(p), 1.0 + 1.0);
  EXPECT_DOUBLE_EQ(independent_variance_of_mean(moments_of({{4, 4, 4}})), 0.0);
  EXPECT_DOUBLE_EQ(independent_variance_of_mean(PixelMoments{}), 0.0);
}

TEST(ErrorEstimate, PowersOfTwoKeepTheLastThreeSums) {
  const PixelMoments p = moments_of({{1, 0, 0}, {3, 0, 0}, {2, 0, 0}, {4, 0, 0}, {5, 0, 0}});
  EXPECT_EQ(p.count, 5u);
  EXPECT_DOUBLE_EQ(p.at_power[0].x, 1.0);   // at 1
  EXPECT_DOUBLE_EQ(p.at_power[1].x, 4.0);   // at 2
  EXPECT_DOUBLE_EQ(p.at_power[2].x, 10.0);  // at 4
  EXPECT_DOUBLE_EQ(p.sum.x, 15.0);
}

// Samples 1, 3, 2, 4 (red): the running mean is 1 at one sample, 2 at two,
// 2.5 at four. d1 = (2 - 1)^2 = 1, d0 = (2.5 - 2)^2 = 0.25: ratio 4 (MSE ~
// n^-2), so MSE(4) = d0 / (4 - 1) = 1/12. The constant pixel beside it adds
// nothing and gets 0; independent samples would have said 5/12 for the first.
TEST(ErrorEstimate, DoublingEstimateByHand) {
  const std::vector<PixelMoments> block = {
      moments_of({{1, 0, 0}, {3, 0, 0}, {2, 0, 0}, {4, 0, 0}}),
      moments_of({{5, 5, 5}, {5, 5, 5}, {5, 5, 5}, {5, 5, 5}})};
  EXPECT_NEAR(independent_variance_of_mean(block[0]), 5.0 / 12.0, 1e-12);
  const std::vector<float> v = variance_of_means(block, 0);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_NEAR(v[0], 1.0 / 12.0, 1e-7);
  EXPECT_EQ(v[1], 0.0f);
}

// Six samples: P = 4 as above, carried to n = 6 as independent samples fall:
// MSE(6) = 1/12 * 4/6.
TEST(ErrorEstimate, CountsPastAPowerOfTwoFallAsIndependentSamples) {
  const std::vector<PixelMoments> block = {
      moments_of({{1, 0, 0}, {3, 0, 0}, {2, 0, 0}, {4, 0, 0}, {2.5f, 0, 0}, {2.5f, 0, 0}})};
  EXPECT_NEAR(variance_of_means(block, 0)[0], 1.0 / 12.0 * (4.0 / 6.0), 1e-7);
}

// A ratio below 2 is noise (scrambled nets converge no slower than
// independent samples) and is held at 2; above 8 it is held at 8.
TEST(ErrorEstimate, TheRatioIsHeldBetweenTwoAndEight) {
  // Running means 1, 2, 2 + 1 = 3 (samples 1, 3, 3, 5): d1 = 1 = d0, ratio 1 -> 2.
  std::vector<PixelMoments> block = {moments_of({{1, 0, 0}, {3, 0, 0}, {3, 0, 0}, {5, 0, 0}})};
  EXPECT_NEAR(variance_of_means(block, 0)[0], 1.0 / (2.0 - 1.0), 1e-6);
  // Means 1, 3, 3.1: d1 = 4, d0 = 0.01, ratio 400 -> 8.
  block = {moments_of({{1, 0, 0}, {5, 0, 0}, {3.2f, 0, 0}, {3.2f, 0, 0}})};
  EXPECT_NEAR(variance_of_means(block, 0)[0], 0.01 / (8.0 - 1.0), 1e-7);
}

// Within a block a pixel's sample variance is the mean over its 3x3
// neighbourhood: an adaptive stop picks the pixels whose samples happen to
// look calm, so their own variance is biased low. A 2x2 block: every pixel's
// neighbourhood is the block. Samples 0 and 2 have sigma^2 = 2, the constant
// pixel 0, so each pixel pools (0 + 2 + 2 + 2) / 4 = 1.5 and its mean of two
// samples has 0.75 (no pixel of four samples: no doubling scale). A pixel of
// one sample has no variance to give.
TEST(ErrorEstimate, ABlocksPixelsPoolTheirNeighbourhoodsVariance) {
  const PixelMoments noisy = moments_of({{0, 0, 0}, {2, 0, 0}});
  const std::vector<PixelMoments> block = {moments_of({{5, 5, 5}, {5, 5, 5}}), noisy, noisy, noisy};
  const std::vector<float> alone = variance_of_means(block, 0);
  EXPECT_EQ(alone[0], 0.0f);
  EXPECT_FLOAT_EQ(alone[1], 1.0f);
  for (float v : variance_of_means(block, 2)) EXPECT_FLOAT_EQ(v, 0.75f);
  const std::vector<PixelMoments> with_single = {moments_of({{9, 9, 9}}), noisy, noisy, noisy};
  const std::vector<float> pooled = variance_of_means(with_single, 2);
  EXPECT_EQ(pooled[0], 0.0f);
  EXPECT_FLOAT_EQ(pooled[1], 1.0f);  // (2 + 2 + 2) / 3 over two samples
}

TEST(ErrorEstimate, PixelsUnderTwoSamplesHaveNoEstimate) {
  const std::vector<PixelMoments> block = {moments_of({{1, 2, 3}}),
                                           moments_of({{1, 0, 0}, {3, 0, 0}})};
  const std::vector<float> v = variance_of_means(block, 0);
  EXPECT_EQ(v[0], 0.0f);
  EXPECT_FLOAT_EQ(v[1], 1.0f);  // no pixel of four samples: sigma^2 / n as it is
  const std::vector<uint32_t> counts = {1, 2};
  EXPECT_DOUBLE_EQ(estimated_rmse(v, counts), 1.0);  // the one-sample pixel is left out
  const std::vector<uint32_t> ones = {1, 1};
  EXPECT_TRUE(std::isnan(estimated_rmse(v, ones)));
}

// Independent draws (no strata): the doublings must find MSE ~ 1/n and the
// frame's estimate must match both sigma^2 / n and the measured error of the
// means. Exponential radiance, a long tail like a path tracer's.
TEST(ErrorEstimate, MatchesTheMeasuredErrorOfIndependentSamples) {
  std::mt19937_64 rng(7);
  std::exponential_distribution<float> radiance(2.0f);  // mean 0.5, variance 0.25
  for (uint32_t n : {16u, 64u, 100u}) {
    std::vector<float> variance;
    std::vector<uint32_t> counts;
    double measured = 0.0;
    const uint32_t pixels = 8192, block = 1024;
    for (uint32_t b = 0; b < pixels / block; ++b) {
      std::vector<PixelMoments> moments(block);
      for (PixelMoments& p : moments) {
        for (uint32_t s = 0; s < n; ++s) p.add({radiance(rng), radiance(rng), radiance(rng)});
        const glm::dvec3 error = p.sum / double(n) - glm::dvec3(0.5);
        measured += error.x * error.x + error.y * error.y + error.z * error.z;
      }
      const std::vector<float> v = variance_of_means(moments, 0);
      variance.insert(variance.end(), v.begin(), v.end());
      counts.insert(counts.end(), block, n);
    }
    const double estimate = estimated_rmse(variance, counts);
    const double truth = std::sqrt(3 * 0.25 / n);
    EXPECT_NEAR(estimate / truth, 1.0, 0.08) << n << " samples";
    EXPECT_NEAR(estimate / std::sqrt(measured / pixels), 1.0, 0.08) << n << " samples";
  }
}

// 32 red samples: 0, 2 alternating (mean 1), then 0.25, 2.25 alternating
// (mean 1.25), so M(16) = 1, M(32) = 1.125, the last move d0 = 1/64. Their
// deviations from 1.125 square to 32.5 in all, sigma^2 = 32.5 / 31, over
// P = 32: what independent samples would move. Ratio 31 / 65.
PixelMoments slowing() {
  std::vector<glm::vec3> samples;
  for (int i = 0; i < 16; ++i) samples.push_back({i % 2 == 0 ? 0.0f : 2.0f, 0, 0});
  for (int i = 0; i < 16; ++i) samples.push_back({i % 2 == 0 ? 0.25f : 2.25f, 0, 0});
  return moments_of(samples);
}

// 0, 2 alternating for all 32: M(16) = M(32), no move, sigma^2 / P = 1 / 31.
PixelMoments settled() {
  std::vector<glm::vec3> samples;
  for (int i = 0; i < 32; ++i) samples.push_back({i % 2 == 0 ? 0.0f : 2.0f, 0, 0});
  return moments_of(samples);
}

TEST(DoublingRatios, ByHandForOnePixel) {
  EXPECT_NEAR(doubling_ratios(std::vector{slowing()}, 0)[0], 31.0 / 65.0, 1e-12);
  // No move: held to 1/64, so the pixel keeps an eighth of its deviation.
  EXPECT_DOUBLE_EQ(doubling_ratios(std::vector{settled()}, 0)[0], 1.0 / 64.0);
  // 16 samples of 0 then 16 of 2: M(16) = 0, M(32) = 1, d0 = 1 against
  // sigma^2 / P = (32 / 31) / 32: ratio 31, above independent samples: 1.
  std::vector<glm::vec3> jump(16, glm::vec3(0.0f));
  jump.resize(32, glm::vec3(2.0f, 0, 0));
  EXPECT_DOUBLE_EQ(doubling_ratios(std::vector{moments_of(jump)}, 0)[0], 1.0);
}

// Past P = 32 the rate stays that of the first 32 samples: 16 more, one of
// them a firefly, move neither the last doubling nor the sigma^2 it is
// judged against, until the count reaches 64.
TEST(DoublingRatios, SamplesPastThePowerOfTwoWaitForTheNext) {
  PixelMoments p = slowing();
  for (int i = 0; i < 16; ++i) p.add({i == 3 ? 100.0f : 1.0f, 0, 0});
  ASSERT_EQ(p.count, 48u);
  EXPECT_NEAR(doubling_ratios(std::vector{p}, 0)[0], 31.0 / 65.0, 1e-12);
}

// A 3x1 block: slowing, one of 31 samples (too few to count), settled. The
// middle pixel pools both others: moves 1/64 + 0 against 32.5/992 + 32/992,
// 31/129. Each end pools itself and the middle. A pixel with no neighbour of
// 32 samples has no rate to judge: 1.
TEST(DoublingRatios, PooledOverTheNeighbourhoodFromThirtyTwoSamples) {
  std::vector<glm::vec3> few(kLeastSamplesForARate - 1, glm::vec3(1.0f));
  few[0] = glm::vec3(9.0f);
  const std::vector<PixelMoments> row = {slowing(), moments_of(few), settled()};
  const std::vector<double> r = doubling_ratios(row, 3);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_NEAR(r[0], 31.0 / 65.0, 1e-12);
  EXPECT_NEAR(r[1], 31.0 / 129.0, 1e-12);
  EXPECT_DOUBLE_EQ(r[2], 1.0 / 64.0);
  EXPECT_DOUBLE_EQ(doubling_ratios(std::vector{moments_of(few)}, 0)[0], 1.0);
}

// The base-2 radical inverse of i: i's bits mirrored about the point.
float van_der_corput(uint32_t i) {
  uint32_t reversed = 0;
  for (int b = 0; b < 32; ++b, i >>= 1) reversed = (reversed << 1) | (i & 1);
  return float(std::ldexp(double(reversed), -32));
}

// What the allocation relies on: independent samples read about 1 (their
// expected move is sigma^2 / P; the hold at 1 and the chi-square spread of
// nine pixels' moves take the mean below it), nested strata of a smooth
// integrand (a shifted van der Corput sequence, whose every power-of-two
// prefix is stratified: its last move is 1/512, a ratio of 0.012) read at
// the floor.
TEST(DoublingRatios, IndependentSamplesReadAboutOneStratifiedOnesFar) {
  std::mt19937_64 rng(11);
  std::exponential_distribution<float> radiance(1.0f);
  std::uniform_real_distribution<float> shift(0.0f, 1.0f);
  const uint32_t width = 16, n = 256;
  std::vector<PixelMoments> independent(width * width), stratified(width * width);
  for (size_t p = 0; p < independent.size(); ++p) {
    const float u = shift(rng);
    for (uint32_t s = 0; s < n; ++s) {
      independent[p].add({radiance(rng), radiance(rng), radiance(rng)});
      const float x = std::fmod(van_der_corput(s) + u, 1.0f);
      stratified[p].add({x, x, x});
    }
  }
  const auto mean = [](const std::vector<double>& v) {
    double sum = 0.0;
    for (double x : v) sum += x;
    return sum / double(v.size());
  };
  EXPECT_GT(mean(doubling_ratios(independent, width)), 0.7);
  EXPECT_LT(mean(doubling_ratios(stratified, width)), 0.02);
}

}  // namespace
}  // namespace dtracer
