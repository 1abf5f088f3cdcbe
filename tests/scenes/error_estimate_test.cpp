// The error estimate (core/frame/error_estimate.h) against errors measured
// where the truth is known: a stratified integrand of known mean sampled as
// the kernel samples a pixel, and rendered scenes, where two frames of
// independent seeds differ by E|a - b|^2 = MSE(a) + MSE(b) (both unbiased).
#include "core/frame/error_estimate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "core/frame/frame_image.h"
#include "core/render/render.h"
#include "core/sampling/pixel_sampler.h"
#include "tests/support/test_render.h"

namespace dtracer {
namespace {

// Per pixel, red an edge across the pixel's first stratified draw (at
// `edge`, which varies over the pixels as an image's edges do), green smooth
// in its second, blue an exponential of an independent draw: mean (2 edge,
// 1/3, 0.2). The strata make red and green converge faster than 1/n, as the
// kernel's first bounce does; blue converges as 1/n.
glm::vec3 integrand(PixelSampler& sampler, float edge) {
  const glm::vec2 uv = sampler.uniform2();
  for (uint32_t d = 1; d < PixelSampler::kStratifiedDraws; ++d) sampler.uniform2();
  const float w = sampler.uniform();  // past the stratified draws
  return {uv.x < edge ? 2.0f : 0.0f, uv.y * uv.y, -0.2f * std::log(1.0f - w)};
}

float edge_of(uint32_t x, uint32_t y) {
  return static_cast<float>(mix_bits((uint64_t{y} << 32) | x) >> 40) * 0x1p-24f;
}

struct Measured {
  double estimate, independent, truth;
};

Measured integrate(uint32_t n, const SampleSequence& sequence) {
  const uint32_t side = 64, block_side = 32;
  std::vector<float> variance(side * side);
  std::vector<uint32_t> counts(side * side, n);
  double squared_error = 0.0, independent = 0.0;
  for (uint32_t by = 0; by < side; by += block_side) {
    for (uint32_t bx = 0; bx < side; bx += block_side) {
      std::vector<PixelMoments> block(block_side * block_side);
      for (uint32_t i = 0; i < block.size(); ++i) {
        const uint32_t x = bx + i % block_side, y = by + i / block_side;
        const float edge = edge_of(x, y);
        for (uint32_t s = 0; s < n; ++s) {
          PixelSampler sampler(sequence, x, y, s);
          block[i].add(integrand(sampler, edge));
        }
        const glm::dvec3 mean(2.0 * edge, 1.0 / 3.0, 0.2);
        const glm::dvec3 e = block[i].sum / double(n) - mean;
        squared_error += e.x * e.x + e.y * e.y + e.z * e.z;
        independent += independent_variance_of_mean(block[i]);
      }
      const std::vector<float> v = variance_of_means(block, block_side);
      for (uint32_t i = 0; i < v.size(); ++i)
        variance[(by + i / block_side) * side + bx + i % block_side] = v[i];
    }
  }
  const double pixels = double(side) * side;
  return {estimated_rmse(variance, counts), std::sqrt(independent / pixels),
          std::sqrt(squared_error / pixels)};
}

// The samples' own variance over n overstates a stratified pixel's error
// (here 1.5x at 16 samples and 2.8x at 256); the doubling estimate does not,
// in the order an adaptive frame takes its samples and in the order of a
// frame of exactly n (shuffled within runs, render.h's sample_sequence). Each
// channel reads one draw, so the two orders give the same sums wherever the
// runs are no longer than n/4: this guards the runs' length, which the
// doubling needs (pixel_sampler_test.cpp tests the shuffle itself).
TEST(ErrorEstimateStatistics, MatchesTheErrorOfStratifiedSamples) {
  for (uint32_t n : {16u, 64u, 256u}) {
    RenderParams fixed;
    fixed.spp = n;
    fixed.seed = 11;
    for (const SampleSequence& sequence : {SampleSequence(11), sample_sequence(fixed)}) {
      const Measured m = integrate(n, sequence);
      std::cout << n << " samples, runs of 2^" << sequence.shuffle_bits << ": estimated RMSE "
                << m.estimate << ", measured " << m.truth << ", sigma/sqrt(n) " << m.independent
                << "\n";
      EXPECT_NEAR(m.estimate / m.truth, 1.0, 0.15) << n << " samples";
      EXPECT_GT(m.independent / m.truth, 1.3) << n << " samples";
    }
  }
}

struct FramePair {
  double estimate, measured;
};

// Two frames of seeds 1 and 2: the root of the mean of their squared
// estimates against sqrt(mean |a - b|^2 / 2).
FramePair frame_pair(const Scene& scene, RenderParams p) {
  p.seed = 1;
  const FrameImage a = test::render_locally(scene, p);
  p.seed = 2;
  const FrameImage b = test::render_locally(scene, p);
  double difference = 0.0;
  for (size_t i = 0; i < a.rgb().size(); ++i) {
    const double d = double(a.rgb()[i]) - double(b.rgb()[i]);
    difference += d * d;
  }
  const double pixels = double(a.width()) * a.height();
  const double ea = a.estimated_rmse(), eb = b.estimated_rmse();
  return {std::sqrt((ea * ea + eb * eb) / 2), std::sqrt(difference / pixels / 2)};
}

RenderParams cornell_frame(const Scene& scene, uint32_t spp, PilotMethod method) {
  RenderParams p = test::small_frame(scene, spp);
  p.pilot = method;
  return p;
}

TEST(ErrorEstimateStatistics, MatchesTheMeasuredErrorOfCornell) {
  const Scene scene = test::load_repo_scene("cornell");
  for (PilotMethod method : {PilotMethod::kOff, PilotMethod::kInterval}) {
    const FramePair f = frame_pair(scene, cornell_frame(scene, 64, method));
    std::cout << "cornell 96x64, 64 spp, psm " << pilot_method_name(method) << ": estimated RMSE "
              << f.estimate << ", measured " << f.measured << "\n";
    EXPECT_NEAR(f.estimate / f.measured, 1.0, 0.25) << pilot_method_name(method);
  }
}

// --target-error: the frame stops near the target on its estimate and on
// the measured error, and stays the same whatever the client count.
TEST(ErrorEstimateStatistics, TargetErrorStopsTheFrameThere) {
  const Scene scene = test::load_repo_scene("cornell");
  RenderParams p = cornell_frame(scene, 1024, PilotMethod::kInterval);
  p.target_error = 0.008;
  const FramePair f = frame_pair(scene, p);
  std::cout << "cornell 96x64, target 0.008: estimated RMSE " << f.estimate << ", measured "
            << f.measured << "\n";
  EXPECT_LE(f.estimate, 1.05 * p.target_error);
  EXPECT_GE(f.estimate, 0.7 * p.target_error);
  EXPECT_NEAR(f.measured / p.target_error, 1.0, 0.25);
  // A looser target takes fewer samples (not 4x: many pixels stop at their
  // minimum, twice the pilot, already).
  p.seed = 1;
  const FrameImage tight = test::render_locally(scene, p);
  p.target_error = 0.016;
  const FrameImage loose = test::render_locally(scene, p);
  uint64_t tight_samples = 0, loose_samples = 0;
  for (uint32_t n : tight.samples()) tight_samples += n;
  for (uint32_t n : loose.samples()) loose_samples += n;
  EXPECT_LT(3 * loose_samples, 2 * tight_samples);
  {  // three clients render the same frame
    EmbreeDevice device;
    ClientSession session(device, scene, test::init_info(p));
    const FrameImage three = test::render_frame(session, p, 3);
    EXPECT_EQ(three.rgb(), loose.rgb());
    EXPECT_EQ(three.samples(), loose.samples());
    EXPECT_EQ(three.variance(), loose.variance());
  }
}

}  // namespace
}  // namespace dtracer
