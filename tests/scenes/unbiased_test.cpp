// Unbiasedness in the manner of Mitsuba 3's test_renders: the path tracer at
// 4096 spp against our own 65536-spp render of cornell (other seeds), a
// per-pixel Z-test on the mean and on the variance, and a global test.
// The Z-tests assume independent samples, and a pixel's samples are
// stratified on purpose (core/sampling/pixel_sampler.h), so each sample here is
// sample 0 of its own frame seed: one uniform point of the scrambled
// sequence, independent of the others. (That every stratified point is
// uniform, so the stratified mean is unbiased, pixel_sampler_test checks.)
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <thread>

#include "core/loader/scene_loader.h"
#include "core/render/render.h"
#include "tests/support/test_render.h"

namespace dtracer {
namespace {

// Per-pixel moments of the per-sample value (mean of R, G, B).
struct Moments {
  std::vector<double> m1, m2, m4;  // E[x], E[(x-mu)^2], E[(x-mu)^4]
  uint32_t n = 0;
};

Moments render_moments(const Scene& scene, const TraceScene& trace, const RenderParams& p) {
  const BlockGrid grid = block_grid(p);
  const size_t pixels = size_t{p.width} * p.height;
  std::vector<double> s1(pixels), s2(pixels), s3(pixels), s4(pixels);
  auto render_some = [&](uint32_t first_block, uint32_t step) {
    TraceStats stats;
    for (uint32_t b = first_block; b < grid.block_count(); b += step) {
      const Block block = grid.block(b);
      std::vector<PixelSamples> work;
      for (uint32_t i = 0; i < block.pixel_count(); ++i) work.push_back({i, 0, 1});
      RenderParams one = p;
      for (uint32_t k = 0; k < p.spp; ++k) {
        one.seed = p.seed + k;
        render_samples(scene, trace, block, one, work, stats,
                       [&](const CameraPacket& packet, const PacketRadiance& radiance) {
                         for (int lane = 0; lane < packet.count; ++lane) {
                           const uint32_t pixel = packet.pixel[lane];
                           const glm::vec3& l = radiance[lane];
                           const size_t i = size_t{block.y + pixel / block.width} * p.width +
                                            block.x + pixel % block.width;
                           const double x = (double(l.x) + l.y + l.z) / 3.0;
                           s1[i] += x;
                           s2[i] += x * x;
                           s3[i] += x * x * x;
                           s4[i] += x * x * x * x;
                         }
                       });
      }
    }
  };
  std::thread other(render_some, 1, 2);  // blocks are independent: two cores
  render_some(0, 2);
  other.join();
  Moments m;
  m.n = p.spp;
  const double n = p.spp;
  for (size_t i = 0; i < pixels; ++i) {
    const double mu = s1[i] / n, e2 = s2[i] / n, e3 = s3[i] / n, e4 = s4[i] / n;
    m.m1.push_back(mu);
    m.m2.push_back(std::max(0.0, e2 - mu * mu) * n / (n - 1));
    m.m4.push_back(e4 - 4 * mu * e3 + 6 * mu * mu * e2 - 3 * mu * mu * mu * mu);
  }
  return m;
}

// Per-pixel Z-tests of the mean and, where both come from the same
// estimator, of the variance; and the global test of the mean.
void expect_agreement(const Moments& test, const Moments& reference, uint32_t width,
                      bool same_estimator) {
  // Two-sided per-pixel threshold 3.89 (alpha = 1e-4): under no bias ~0.08 of
  // 768 pixels fail each test; a bias of a few sigma fails many.
  const double threshold = 3.89;
  size_t mean_failures = 0, variance_failures = 0;
  double z_sum = 0.0;
  const size_t pixels = test.m1.size();
  for (size_t i = 0; i < pixels; ++i) {
    const double se = std::sqrt(test.m2[i] / test.n + reference.m2[i] / reference.n);
    const double z_mean = se > 0 ? (test.m1[i] - reference.m1[i]) / se : 0.0;
    // Var(s^2) ~ (mu4 - sigma^4) / n. Under the null both renders share one
    // distribution, so its fourth moment comes from the reference: 4096
    // samples of a shadowed pixel rarely hold the rare bright paths that
    // dominate mu4, and would understate it.
    const double kurtosis_term = std::max(0.0, reference.m4[i] - reference.m2[i] * reference.m2[i]);
    const double se_var = std::sqrt(kurtosis_term / test.n + kurtosis_term / reference.n);
    const double z_var = se_var > 0 ? (test.m2[i] - reference.m2[i]) / se_var : 0.0;
    mean_failures += std::fabs(z_mean) > threshold;
    variance_failures += same_estimator && std::fabs(z_var) > threshold;
    if ((same_estimator && std::fabs(z_var) > threshold) || std::fabs(z_mean) > threshold) {
      std::cout << "pixel " << i % width << "," << i / width << ": z mean " << z_mean
                << ", z variance " << z_var << "\n";
    }
    z_sum += z_mean;
  }
  const double pass_mean = 1.0 - double(mean_failures) / pixels;
  const double pass_variance = 1.0 - double(variance_failures) / pixels;
  std::cout << "pixels passing: mean " << 100 * pass_mean << " %, variance " << 100 * pass_variance
            << " %; global z " << z_sum / std::sqrt(double(pixels)) << "\n";
  EXPECT_GE(pass_mean, 0.9975);
  EXPECT_GE(pass_variance, 0.9975);
  // All pixels together: the mean z of unbiased pixels is N(0, 1/pixels).
  EXPECT_LT(std::fabs(z_sum / std::sqrt(double(pixels))), 4.0);
}

// Every roulette policy against one reference (the default policy's): each
// mean must agree with it within noise, and the default's variance too (the
// policies differ in variance on purpose: that is what they are for).
TEST(Unbiased, CornellAt4096SppAgreesWithA65536SppReference) {
  const Scene scene = test::load_repo_scene("cornell");
  EmbreeDevice device;
  const TraceScene trace(device, scene);
  RenderParams p;
  p.width = 32;
  p.height = 24;
  p.block_width = p.block_height = 8;
  p.algorithm = Algorithm::kPathTracing;
  p.bounces = 5;
  p.camera = initial_camera(scene, p.width, p.height);
  p.spp = 65536;
  p.seed = 1u << 20;  // seeds 2^20 ... 2^20 + 65535
  const Moments reference = render_moments(scene, trace, p);
  for (const auto& [name, roulette] : kRouletteNames) {
    SCOPED_TRACE(std::string("roulette ") + std::string(name));
    p.roulette = roulette;
    p.spp = 4096;
    p.seed = 1;  // seeds 1 ... 4096
    expect_agreement(render_moments(scene, trace, p), reference, p.width,
                     roulette == RenderParams{}.roulette);
  }
}

}  // namespace
}  // namespace dtracer
