#include "core/adaptive/adaptive.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/render/adaptive_render.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

PixelEstimate estimate_of(std::initializer_list<float> grey_samples) {
  PixelEstimate p;
  uint32_t i = 0;
  for (float v : grey_samples) p.add(glm::vec3(v), 1.0f, i++);
  return p;
}

TEST(Adaptive, StudentTQuantilesMatchTables) {
  EXPECT_NEAR(student_t_quantile(0.95, 10), 2.262157, 1e-6);  // t_{0.975, 9}
  EXPECT_NEAR(student_t_quantile(0.99, 5), 4.604095, 1e-6);   // t_{0.995, 4}
  EXPECT_NEAR(student_t_quantile(0.9999, 31), 4.4824, 1e-4);  // t_{0.99995, 30}
}

// The interval [mean - h, mean + h], h = t s / sqrt(n), must map to less than
// one 8-bit sRGB level. Worked by hand for a pixel around display value 0.5,
// where the sRGB curve's slope is 1.055/2.4 * 0.5^(1/2.4 - 1) = 0.6586.
TEST(Adaptive, ConfidenceIntervalStopAgainstHandComputedCases) {
  auto alternating = [](float centre, float delta, int n) {
    PixelEstimate p;
    for (int i = 0; i < n; ++i) p.add(glm::vec3(i % 2 ? centre + delta : centre - delta), 1, i);
    return p;
  };
  // n = 100, s = 0.001 * sqrt(100/99), t_{0.99995, 99} = 4.0533:
  // h = 4.0533e-4, width 2 h 0.6586 = 5.3e-4 < 1/255 = 3.9e-3: stops.
  EXPECT_TRUE(confidence_interval_converged(alternating(0.5f, 0.001f, 100), 0.9999, 4));
  // Ten times the spread: width 5.3e-3 > 3.9e-3: goes on.
  EXPECT_FALSE(confidence_interval_converged(alternating(0.5f, 0.01f, 100), 0.9999, 4));
  // The same spread at a looser level: t_{0.75, 99} = 0.6770, width 9e-4: stops.
  EXPECT_TRUE(confidence_interval_converged(alternating(0.5f, 0.01f, 100), 0.5, 4));
  // No spread stops at once, but never before the block's minimum.
  EXPECT_TRUE(confidence_interval_converged(estimate_of({0.3f, 0.3f, 0.3f, 0.3f}), 0.9999, 4));
  EXPECT_FALSE(confidence_interval_converged(estimate_of({0.3f, 0.3f, 0.3f, 0.3f}), 0.9999, 8));
  // Radiance beyond the range clamps to 1: a saturated pixel is certain.
  EXPECT_TRUE(confidence_interval_converged(estimate_of({5, 9, 2, 7}), 0.9999, 4));
}

// The interval may span sqrt(n / spp) levels: at n = 100 of 400 half a level.
// alternating(0.5, 0.001, 100) above spans 5.3e-4 of display value, 0.136 levels.
TEST(Adaptive, ConfidenceIntervalToleranceGrowsAsTheSquareRootOfTheSamples) {
  EXPECT_DOUBLE_EQ(ci_tolerance_levels(64, 256), 0.5);
  EXPECT_DOUBLE_EQ(ci_tolerance_levels(16, 256), 0.25);
  EXPECT_DOUBLE_EQ(ci_tolerance_levels(256, 256), 1.0);
  EXPECT_DOUBLE_EQ(ci_tolerance_levels(300, 256), 1.0);
  PixelEstimate p;
  for (int i = 0; i < 100; ++i) p.add(glm::vec3(i % 2 ? 0.501f : 0.499f), 1, i);
  EXPECT_TRUE(confidence_interval_converged(p, 0.9999, 4, 0.2));
  EXPECT_FALSE(confidence_interval_converged(p, 0.9999, 4, 0.1));
}

// The CI takes the larger of the pixel's own variance and its neighbourhood's.
TEST(Adaptive, PooledVarianceAgainstHandComputedCases) {
  // {0.1, 0.1, 0.3, 0.3}: mean 0.2, s^2 = 4 0.01 / 3.
  const PixelEstimate spread = estimate_of({0.1f, 0.1f, 0.3f, 0.3f});
  EXPECT_NEAR(sample_variance(spread).x, 0.04 / 3.0, 1e-7);
  EXPECT_EQ(sample_variance(estimate_of({0.3f})).x, 0.0);
  // A pixel without spread stops on its own, but not with a neighbourhood of
  // s^2 = 0.01: h = t_{0.99995, 3} 0.1 / 2 = 28.0 * 0.05 = 1.4.
  const PixelEstimate calm = estimate_of({0.3f, 0.3f, 0.3f, 0.3f});
  EXPECT_TRUE(confidence_interval_converged(calm, 0.9999, 4, 1.0, glm::dvec3(0.0)));
  EXPECT_FALSE(confidence_interval_converged(calm, 0.9999, 4, 1.0, glm::dvec3(0.01)));
  // A pooled variance below its own does not loosen a noisy pixel.
  EXPECT_FALSE(confidence_interval_converged(spread, 0.9999, 4, 1.0, glm::dvec3(0.0)));
  // 3 x 3, the centre `spread`, the rest calm, the bottom-right corner with
  // one sample (not counted). The corner 0's neighbourhood is {0, 1, 3, 4}:
  // s^2 / 4; the centre's all nine but 8: s^2 / 8; pixel 2's {1, 2, 4, 5}: s^2 / 4.
  std::vector<PixelEstimate> pixels(9, calm);
  pixels[4] = spread;
  pixels[8] = estimate_of({0.9f});
  const BlockPixels block{pixels, 3};
  const double s2 = 0.04 / 3.0;
  EXPECT_NEAR(neighbourhood_variance(block, 0).x, s2 / 4.0, 1e-7);
  EXPECT_NEAR(neighbourhood_variance(block, 4).x, s2 / 8.0, 1e-7);
  EXPECT_NEAR(neighbourhood_variance(block, 2).x, s2 / 4.0, 1e-7);
  // Pixel 5's {1, 2, 4, 5, 7, 8}, 8 not counted: s^2 / 5.
  EXPECT_NEAR(neighbourhood_variance(block, 5).x, s2 / 5.0, 1e-7);
}

// No pixel stops on its pilot alone: the least stop is twice the pilot.
TEST(Adaptive, StopMinimumIsAtLeastTwiceThePilot) {
  EXPECT_EQ(round_samples(256), 4u);
  EXPECT_EQ(stop_minimum(16, 256), 32u);    // pilot 16, not 16 + a round of 4
  EXPECT_EQ(stop_minimum(100, 256), 100u);  // the eq. 4.4 minimum above that
  EXPECT_EQ(stop_minimum(4, 64), 8u);       // pilot 4
  EXPECT_EQ(stop_minimum(4, 5), 5u);        // never past the maximum
}

// A round goes half the way to where the interval would stop (n * excess),
// at least round_samples, never past the maximum; fixed rounds under a time limit.
TEST(Adaptive, NextRoundGoesHalfTheWayToThePredictedStop) {
  RenderParams params;
  params.spp = 256;                                     // rounds of 4
  EXPECT_EQ(next_round_samples(20, 3.0, params), 20u);  // stop near 60: 20 of the 40
  EXPECT_EQ(next_round_samples(40, 1.5, params), 10u);  // stop near 60 still
  EXPECT_EQ(next_round_samples(50, 1.05, params), 4u);  // 1.25: a round at least
  EXPECT_EQ(next_round_samples(250, 3.0, params), 6u);  // the maximum is 6 away
  EXPECT_EQ(next_round_samples(254, 1.01, params), 2u);  // less than a round left
  EXPECT_EQ(next_round_samples(256, 3.0, params), 0u);
  params.time_limit = 10.0;
  EXPECT_EQ(next_round_samples(20, 3.0, params), 4u);
}

// The interval of alternating(0.5, 0.01, 100) spans 5.3e-3 of display value,
// 1.37 levels: excess 1.37 at one level, 2.74 at half a level.
TEST(Adaptive, IntervalExcessAgainstHandComputedCases) {
  PixelEstimate p;
  for (int i = 0; i < 100; ++i) p.add(glm::vec3(i % 2 ? 0.51f : 0.49f), 1, i);
  EXPECT_NEAR(interval_excess(p, 0.9999, 1.0, glm::dvec3(0.0)), 1.37, 0.01);
  EXPECT_NEAR(interval_excess(p, 0.9999, 0.5, glm::dvec3(0.0)), 2.74, 0.02);
  EXPECT_EQ(interval_excess(estimate_of({0.3f, 0.3f}), 0.9999, 1.0, glm::dvec3(0.0)), 0.0);
  EXPECT_TRUE(std::isinf(interval_excess(estimate_of({0.3f}), 0.9999, 1.0, glm::dvec3(0.0))));
}

// next_samples: 0 once stopped or at the maximum; below the minimum what is
// lacking (a round under a time limit); else a round towards the stop.
TEST(Adaptive, NextSamplesAgainstHandComputedPixels) {
  RenderParams params;
  params.spp = 256;
  params.pilot = PilotMethod::kInterval;
  auto block_of = [](const PixelEstimate& p) { return BlockPixels{{&p, 1}, 1}; };
  const PixelEstimate calm = estimate_of({0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f});
  EXPECT_EQ(next_samples(block_of(calm), 0, params, 4), 0u);
  EXPECT_EQ(next_samples(block_of(calm), 0, params, 32), 24u);
  params.time_limit = 10.0;
  EXPECT_EQ(next_samples(block_of(calm), 0, params, 32), 4u);
  params.time_limit = 0.0;
  PixelEstimate noisy;
  for (int i = 0; i < 100; ++i) noisy.add(glm::vec3(i % 2 ? 0.51f : 0.49f), 1, i);
  // Tolerance sqrt(100/256) = 0.625 levels, excess 1.37 / 0.625 = 2.19:
  // stop near 219, half the way 60.
  EXPECT_NEAR(next_samples(block_of(noisy), 0, params, 20), 60.0, 1.0);
  PixelEstimate full = noisy;
  full.count = 256;
  EXPECT_EQ(next_samples(block_of(full), 0, params, 20), 0u);
}

TEST(Adaptive, PilotMetricsAndMinimaAgainstHandComputedBlocks) {
  // Contrast: pixel means 0.2, 0.7, 0.5 -> 0.7 - 0.2.
  const std::vector<PilotPixel> pixels = {{0.4, 0.08, 2}, {1.4, 0.98, 2}, {1.0, 0.5, 2}};
  EXPECT_NEAR(block_metric(PilotMethod::kContrast, pixels), 0.5, 1e-12);
  // Inverse SNR of the samples {1, 1, 3, 3}: mean 2, s = sqrt(4/3) -> 0.57735.
  const std::vector<PilotPixel> snr = {{2.0, 2.0, 2}, {6.0, 18.0, 2}};
  EXPECT_NEAR(block_metric(PilotMethod::kSnr, snr), std::sqrt(4.0 / 3.0) / 2.0, 1e-12);
  EXPECT_EQ(block_metric(PilotMethod::kSnr, std::vector<PilotPixel>{{0, 0, 4}}), 0.0);
  // Eq. 4.4 with spp 64 (pilot 4): metric / worst * 64, at least the pilot.
  const std::vector<double> metrics = {0.0, 0.5, 1.0, 0.25, 0.01};
  EXPECT_EQ(block_minima(metrics, 64), (std::vector<uint32_t>{4, 32, 64, 16, 4}));
  EXPECT_EQ(block_minima(std::vector<double>{0.0, 0.0}, 64), (std::vector<uint32_t>{4, 4}));
}

TEST(Adaptive, HalfBufferErrorAgainstHandComputedCases) {
  // Even samples 0.50, odd 0.52 (grey): |A - B| summed = 0.06, brightness
  // sum 1.53: error = 0.06 / sqrt(1.5301) = 0.0485 > 0.01.
  EXPECT_NEAR(half_buffer_error(estimate_of({0.50f, 0.52f, 0.50f, 0.52f})), 0.048505, 1e-5);
  // 0.500 / 0.501: error = 0.003 / sqrt(1.5016) = 0.00245 < 0.01.
  EXPECT_NEAR(half_buffer_error(estimate_of({0.500f, 0.501f, 0.500f, 0.501f})), 0.0024482, 1e-6);
  // An odd count: A holds two samples, B one. 0.06 / sqrt(1.5201) = 0.04866.
  EXPECT_NEAR(half_buffer_error(estimate_of({0.50f, 0.52f, 0.50f})), 0.048665, 1e-5);
  EXPECT_EQ(half_buffer_error(estimate_of({0.5f, 0.5f, 0.5f})), 0.0);
  EXPECT_EQ(half_buffer_error(estimate_of({0.5f})), std::numeric_limits<double>::infinity());
}

// The error is filtered: a pixel stops only when its whole 3x3 neighbourhood
// within the block is below the threshold.
TEST(Adaptive, HalfBufferStopLooksAtTheNeighbourhoodWithinTheBlock) {
  const PixelEstimate calm = estimate_of({0.500f, 0.501f, 0.500f, 0.501f});  // 0.00245
  const PixelEstimate noisy = estimate_of({0.50f, 0.52f, 0.50f, 0.52f});     // 0.0485
  // 3 x 3, the top-left corner noisy.
  std::vector<PixelEstimate> pixels(9, calm);
  pixels[0] = noisy;
  const BlockPixels block{pixels, 3};
  const std::vector<bool> stops = {false, false, true, false, false, true, true, true, true};
  for (uint32_t i = 0; i < 9; ++i)
    EXPECT_EQ(half_buffer_converged(block, i, 4), stops[i]) << "pixel " << i;
  for (uint32_t i = 0; i < 9; ++i)
    EXPECT_FALSE(half_buffer_converged(block, i, 8)) << "pixel " << i << " below its minimum";
  // A 3 x 1 block: its rows have no pixels above or below.
  const std::vector<PixelEstimate> row = {noisy, calm, calm};
  EXPECT_FALSE(half_buffer_converged(BlockPixels{row, 3}, 1, 4));
  EXPECT_TRUE(half_buffer_converged(BlockPixels{row, 3}, 2, 4));  // 0 is two pixels away
}

// The stop judges clamp(L / stop_range). Below 0.0031308 of the stop range
// the sRGB curve is 12.92 x, so "less than one 8-bit level" is an absolute
// bound on linear radiance: 2 h 12.92 / S < 1/255, i.e. h < S / 6589 (0.1554
// at S = 1024). Brighter, a level is wider in radiance: the bound is relative.
TEST(Adaptive, ConfidenceIntervalStopAtTheStopRangeAgainstHandComputedCases) {
  auto alternating = [](float centre, float delta, int n, float stop_range) {
    PixelEstimate p;
    for (int i = 0; i < n; ++i)
      p.add(glm::vec3(i % 2 ? centre + delta : centre - delta), stop_range, i);
    return p;
  };
  // n = 100, L = 0.5 +- delta: s = 1.00504 delta, h = t_{0.99995, 99} s / 10 = 0.40737 delta.
  // delta 0.35: h = 0.1426 < 0.1554, stops; delta 0.42: h = 0.1711, goes on.
  EXPECT_TRUE(confidence_interval_converged(alternating(0.5f, 0.35f, 100, 1024), 0.9999, 4));
  EXPECT_FALSE(confidence_interval_converged(alternating(0.5f, 0.42f, 100, 1024), 0.9999, 4));
  // At a quarter of the stop range the bound is a quarter: 0.0389 < h = 0.1426, goes on.
  EXPECT_FALSE(confidence_interval_converged(alternating(0.5f, 0.35f, 100, 256), 0.9999, 4));
  // L = 100 is display value 0.09766, where the sRGB slope is
  // 1.055/2.4 * 0.09766^(1/2.4 - 1) = 1.7075: h < 1024 / (2 255 1.7075) = 1.176.
  // delta 2.6: h = 1.059, stops; delta 3.2: h = 1.304, goes on.
  EXPECT_TRUE(confidence_interval_converged(alternating(100.0f, 2.6f, 100, 1024), 0.9999, 4));
  EXPECT_FALSE(confidence_interval_converged(alternating(100.0f, 3.2f, 100, 1024), 0.9999, 4));
}

// A small lit scene for the renderer tests.
struct Fixture {
  Scene scene;
  EmbreeDevice device;
  std::unique_ptr<TraceScene> trace;
  RenderParams params;
  Fixture(PilotMethod method) {
    Material m = test::diffuse_material(glm::vec3(0.6f));
    m.specular = glm::vec3(0.3f);
    m.exponent = 50.0f;
    const uint32_t id = test::add_material(scene, m);
    test::add_floor(scene, 0.0f, 0.0f, 3.0f, 0.0f, id);
    test::add_icosphere(scene, {0.0f, 0.0f, 0.6f}, 0.5f, 2, false, id);
    scene.lights.push_back({"lamp", {1.0f, -1.0f, 3.0f}, glm::vec3(20.0f)});
    const uint32_t light_face = static_cast<uint32_t>(scene.faces.size());
    test::add_triangle(scene, {-1, -1, 4}, {1, 1, 4}, {1, -1, 4}, id);
    scene.area_lights.push_back({"panel", 30.0f, {light_face}});
    trace = std::make_unique<TraceScene>(device, scene);
    params.width = 40;
    params.height = 30;
    params.block_width = params.block_height = 10;
    params.algorithm = Algorithm::kPathTracing;
    params.spp = 64;
    params.pilot = method;
    params.camera = {{0.0f, -4.0f, 2.0f}, {0.0f, 0.0f, 0.4f}, {0.0f, 0.0f, 1.0f}, 40.0f};
  }
};

// Pilots every block of `renderer`, writing their metrics.
void pilot(AdaptiveRenderer& renderer, std::vector<double>& metrics) {
  while (!renderer.all_piloted()) {
    for (const auto& [b, metric] : renderer.run_round().piloted) metrics[b] = metric;
  }
}

// Renderers over any groups of blocks, not only b mod N (a property of
// AdaptiveRenderer itself; how a client's blocks come and go is
// client/session's, tested there).
std::vector<BlockRadiance> render_split(Fixture& f,
                                        const std::vector<std::vector<uint32_t>>& groups) {
  const BlockGrid grid = block_grid(f.params);
  std::vector<BlockRadiance> out(grid.block_count());
  std::vector<std::unique_ptr<AdaptiveRenderer>> renderers;
  std::vector<double> metrics(grid.block_count());
  for (const auto& group : groups) {
    renderers.push_back(std::make_unique<AdaptiveRenderer>(f.scene, *f.trace, f.params));
    for (uint32_t b : group) renderers.back()->add_block(b);
    pilot(*renderers.back(), metrics);
  }
  const std::vector<uint32_t> minima = block_minima(metrics, f.params.spp);
  for (size_t g = 0; g < groups.size(); ++g) {
    renderers[g]->set_minima(minima);
    while (!renderers[g]->finished()) renderers[g]->run_round();
    for (uint32_t b : groups[g]) out[b] = renderers[g]->result(b);
  }
  return out;
}

// A block let go (sent, or cancelled) is neither sampled nor listed; the
// others come out as if it had never been there.
TEST(AdaptiveRenderer, ABlockLetGoIsNoLongerRendered) {
  Fixture f(PilotMethod::kInterval);
  const auto alone = render_split(f, {{3}});
  AdaptiveRenderer renderer(f.scene, *f.trace, f.params);
  for (uint32_t b : {7u, 3u}) renderer.add_block(b);
  renderer.run_round();  // block 7's pilot
  renderer.remove_block(7);
  EXPECT_EQ(renderer.unfinished_blocks(), std::vector<uint32_t>{3});
  while (!renderer.finished()) renderer.run_round();
  EXPECT_EQ(renderer.result(3).rgb, alone[3].rgb);
  EXPECT_EQ(renderer.result(3).samples, alone[3].samples);
  renderer.remove_block(3);
  EXPECT_TRUE(renderer.unfinished_blocks().empty());
  renderer.remove_block(3);  // twice: nothing happens
}

TEST(AdaptiveRenderer, WithoutATimeLimitTheImageIgnoresHowBlocksAreShared) {
  for (PilotMethod method : {PilotMethod::kSnr, PilotMethod::kContrast, PilotMethod::kHalfBuffer,
                             PilotMethod::kInterval}) {
    Fixture f(method);
    const auto one = render_split(f, {{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}});
    const auto three = render_split(f, {{0, 3, 6, 9}, {1, 4, 7, 10}, {2, 5, 8, 11}});
    uint64_t total = 0, fewer = 0;
    for (size_t b = 0; b < one.size(); ++b) {
      EXPECT_EQ(one[b].rgb, three[b].rgb) << "block " << b;
      EXPECT_EQ(one[b].samples, three[b].samples) << "block " << b;
      for (uint32_t n : one[b].samples) {
        EXPECT_GE(n, pilot_samples(f.params.spp));
        EXPECT_LE(n, f.params.spp);
        total += n;
        fewer += n < f.params.spp;
      }
    }
    EXPECT_GT(fewer, 0u) << "some pixel stops early";
    EXPECT_LT(total, 64u * 40 * 30);
  }
}

TEST(AdaptiveRenderer, NoPixelStopsBeforeItsBlocksMinimum) {
  Fixture f(PilotMethod::kSnr);
  const BlockGrid grid(40, 30, 10, 10);
  AdaptiveRenderer renderer(f.scene, *f.trace, f.params);
  std::vector<double> metrics(grid.block_count());
  for (uint32_t b = 0; b < grid.block_count(); ++b) renderer.add_block(b);
  pilot(renderer, metrics);
  const std::vector<uint32_t> minima = block_minima(metrics, f.params.spp);
  renderer.set_minima(minima);
  while (!renderer.finished()) renderer.run_round();
  bool some_block_above_pilot = false;
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    for (uint32_t n : renderer.result(b).samples) {
      ASSERT_GE(n, minima[b]) << "block " << b;
      ASSERT_GT(n, pilot_samples(f.params.spp)) << "block " << b << " stopped at the pilot";
    }
    some_block_above_pilot |= minima[b] > pilot_samples(f.params.spp);
  }
  EXPECT_TRUE(some_block_above_pilot) << "no block left at the pilot only";
}

// interval is the per-pixel Student-t stop of snr and contrast with no eq.
// 4.4 minimum: the frame contrast renders when every block's minimum is the
// pilot, with no MINIMA round trip.
TEST(AdaptiveRenderer, IntervalIsTheStudentTStopWithoutBlockMinima) {
  EXPECT_FALSE(needs_block_minima(PilotMethod::kInterval));
  for (const auto& [name, method] : kPilotMethodNames) {
    const bool student_t = method == PilotMethod::kSnr || method == PilotMethod::kContrast ||
                           method == PilotMethod::kInterval;
    EXPECT_EQ(uses_confidence_interval(method), student_t) << name;
  }
  const BlockGrid grid(40, 30, 10, 10);
  auto render = [&](PilotMethod method) {
    Fixture f(method);
    AdaptiveRenderer renderer(f.scene, *f.trace, f.params);
    for (uint32_t b = 0; b < grid.block_count(); ++b) renderer.add_block(b);
    std::vector<double> metrics(grid.block_count());
    pilot(renderer, metrics);
    if (!renderer.has_minima()) {
      renderer.set_minima(std::vector<uint32_t>(grid.block_count(), pilot_samples(f.params.spp)));
    }
    while (!renderer.finished()) renderer.run_round();
    std::vector<BlockRadiance> out;
    for (uint32_t b = 0; b < grid.block_count(); ++b) out.push_back(renderer.result(b));
    return out;
  };
  const auto interval = render(PilotMethod::kInterval);
  const auto contrast = render(PilotMethod::kContrast);
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    EXPECT_EQ(interval[b].rgb, contrast[b].rgb) << "block " << b;
    EXPECT_EQ(interval[b].samples, contrast[b].samples) << "block " << b;
  }
}

// The display range is the viewer's: only the stop range moves the samples.
TEST(AdaptiveRenderer, TheStopRangeDecidesTheSamplesAndTheDisplayRangeDoesNot) {
  for (PilotMethod method : {PilotMethod::kSnr, PilotMethod::kHalfBuffer}) {
    Fixture f(method);
    const std::vector<std::vector<uint32_t>> all = {{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}};
    f.params.range = 1.0f;
    const auto shown_at_1 = render_split(f, all);
    f.params.range = 64.0f;
    const auto shown_at_64 = render_split(f, all);
    f.params.stop_range = 1.0f;
    const auto stopped_at_1 = render_split(f, all);
    uint64_t differ = 0;
    for (size_t b = 0; b < shown_at_1.size(); ++b) {
      EXPECT_EQ(shown_at_1[b].rgb, shown_at_64[b].rgb) << "block " << b;
      EXPECT_EQ(shown_at_1[b].samples, shown_at_64[b].samples) << "block " << b;
      differ += shown_at_1[b].samples != stopped_at_1[b].samples;
    }
    EXPECT_GT(differ, 0u) << pilot_method_name(method);
  }
}

// A clock that runs out after `packets` questions: the renderer asks before
// each packet of kPacketWidth samples, so it stops within one packet's work,
// except that a block's first round is taken whole: every pixel gets a
// sample. The counts are of eight-sample packets' worth, the same samples in
// either kernel width.
TEST(AdaptiveRenderer, TimeLimitStopsWithinOnePacketAndEveryBlockIsReturned) {
  Fixture f(PilotMethod::kOff);
  f.params.time_limit = 3600.0;  // there is a limit; the clock below decides when it is reached
  const BlockGrid grid(40, 30, 10, 10);
  for (const int eights : {1, 50, 400}) {
    const int packets = std::max(1, eights * 8 / kPacketWidth);
    int asked = 0;
    const AdaptiveRenderer::OutOfTime out_of_time = [&] { return ++asked > packets; };
    AdaptiveRenderer renderer(f.scene, *f.trace, f.params);
    for (uint32_t b = 0; b < grid.block_count(); ++b) renderer.add_block(b);
    while (!renderer.finished() && asked <= packets) renderer.run_round(out_of_time);
    uint64_t samples = 0;
    uint32_t least = ~0u, most = 0;
    for (uint32_t b = 0; b < grid.block_count(); ++b) {
      const BlockRadiance r = renderer.result(b);
      ASSERT_EQ(r.samples.size(), grid.block(b).pixel_count());
      for (uint32_t n : r.samples) {
        samples += n;
        least = std::min(least, n);
        most = std::max(most, n);
      }
      for (float v : r.rgb) ASSERT_TRUE(std::isfinite(v));
    }
    // The 1200 pixels' first samples, then up to `packets` packets in all,
    // no more: each holds kPacketWidth samples, or 4 at the end of a 10 x 10
    // block's pixel list.
    const uint64_t first = 1200;
    EXPECT_LE(samples, std::max(first, uint64_t(packets) * kPacketWidth));
    EXPECT_GE(samples, std::max(first, uint64_t(packets) * kPacketWidth / 2));
    EXPECT_GE(least, 1u) << "a block was starved";
    EXPECT_LE(most - least, 1u);
  }
}

}  // namespace
}  // namespace dtracer

namespace dtracer {
namespace {

// Without a time limit a round works on one block, the first taken on that
// can go on, and its pilot is one round (packets of one pixel's samples);
// with one, a round goes over every block, a sample per pixel of the pilot
// each, so that a cut leaves no block more than a sample behind.
TEST(AdaptiveRenderer, ThePilotTakesOneRoundUnlessTimeIsLimited) {
  for (const double time_limit : {0.0, 3600.0}) {
    Fixture f(PilotMethod::kContrast);
    f.params.time_limit = time_limit;
    ASSERT_GT(pilot_samples(f.params.spp), 1u);  // else the two cases are one
    const BlockGrid grid(40, 30, 10, 10);
    AdaptiveRenderer renderer(f.scene, *f.trace, f.params);
    for (uint32_t b : {5u, 0u, 1u, 2u, 3u, 4u, 6u, 7u, 8u, 9u, 10u, 11u}) renderer.add_block(b);
    const AdaptiveRenderer::RoundResult round = renderer.run_round();
    for (uint32_t b = 0; b < grid.block_count(); ++b) {
      const uint32_t expected = time_limit > 0.0 ? 1u : b == 5 ? pilot_samples(f.params.spp) : 0u;
      for (uint32_t n : renderer.result(b).samples) ASSERT_EQ(n, expected) << "block " << b;
    }
    EXPECT_FALSE(renderer.all_piloted());
    EXPECT_EQ(round.piloted.size(), time_limit == 0.0 ? 1u : 0u);
    if (time_limit == 0.0) {
      EXPECT_EQ(round.piloted.front().first, 5u) << "the first taken on";
    }
  }
}

// Under a time limit, once every block has its pilot, a round given the rays
// its time allows spends about half of them (at most what was traced so
// far), across all blocks, on the pixels whose samples vary: a pixel that
// sees only the black sky, with only sky around it, takes nothing more.
TEST(AdaptiveRenderer, AnAllocatedRoundSpendsItsRaysWhereTheSamplesVary) {
  Fixture f(PilotMethod::kInterval);
  f.params.time_limit = 3600.0;
  f.params.spp = 4096;  // nothing stops: only the allocation decides
  const BlockGrid grid = block_grid(f.params);
  AdaptiveRenderer renderer(f.scene, *f.trace, f.params);
  for (uint32_t b = 0; b < grid.block_count(); ++b) renderer.add_block(b);
  while (!renderer.all_piloted()) renderer.run_round();
  std::vector<BlockRadiance> before;
  for (uint32_t b = 0; b < grid.block_count(); ++b) before.push_back(renderer.result(b));
  const auto traced = [&] { return double(renderer.stats().rays + renderer.stats().shadow_rays); };
  const double pilot_rays = traced();
  const double rays_left = 1.2 * pilot_rays;  // the round may spend 0.6 of the pilot's rays
  renderer.run_round({}, rays_left);
  EXPECT_NEAR(traced() - pilot_rays, 0.5 * rays_left, 0.15 * rays_left);
  uint32_t sky = 0, sky_sampled = 0;
  double deviation_sum[2] = {0.0, 0.0};  // of lit pixels not sampled, sampled
  uint32_t lit[2] = {0, 0};
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    const Block block = grid.block(b);
    const BlockRadiance after = renderer.result(b);
    const auto dark = [&](int x, int y) {
      if (x < 0 || y < 0 || x >= int(block.width) || y >= int(block.height)) return true;
      const size_t i = size_t(y) * block.width + x;
      return before[b].rgb[3 * i] == 0.0f && before[b].rgb[3 * i + 1] == 0.0f &&
             before[b].rgb[3 * i + 2] == 0.0f;
    };
    for (uint32_t i = 0; i < block.pixel_count(); ++i) {
      const int x = int(i % block.width), y = int(i / block.width);
      bool sky_around = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) sky_around = sky_around && dark(x + dx, y + dy);
      const bool sampled = after.samples[i] > before[b].samples[i];
      if (sky_around) {
        ++sky, sky_sampled += sampled;
      } else if (!dark(x, y)) {
        ++lit[sampled];
        deviation_sum[sampled] += std::sqrt(before[b].variance[i] * before[b].samples[i]);
      }
    }
  }
  ASSERT_GT(sky, 0u) << "the view has sky";
  EXPECT_EQ(sky_sampled, 0u);
  // Not every lit pixel is below its share yet; those that are vary more.
  ASSERT_GT(lit[0], 0u);
  ASSERT_GT(lit[1], 0u);
  EXPECT_GT(deviation_sum[1] / lit[1], 1.5 * deviation_sum[0] / lit[0]);
}

// Under a time limit a block whose every pixel has stopped keeps its share of
// the rounds: had it gone, its error would stay as it was while the rest of
// the time went to the blocks still open (large budgets stalled so). So the
// blocks go together, in the round that settles the last of them. With a
// target error a block goes once it meets its share of E.
TEST(AdaptiveRenderer, UnderATimeLimitSettledBlocksShareUntilTheLastSettles) {
  for (const double target_error : {0.0, 0.02}) {
    Fixture f(PilotMethod::kInterval);
    f.params.time_limit = 3600.0;
    f.params.target_error = target_error;
    const BlockGrid grid = block_grid(f.params);
    AdaptiveRenderer renderer(f.scene, *f.trace, f.params);
    for (uint32_t b = 0; b < grid.block_count(); ++b) renderer.add_block(b);
    while (!renderer.all_piloted()) renderer.run_round();
    std::vector<size_t> completed_per_round;
    for (int round = 0; round < 100 && !renderer.finished(); ++round) {
      const TraceStats& traced = renderer.stats();
      const double rays_left = 4.0 * double(traced.rays + traced.shadow_rays);
      const size_t completed = renderer.run_round({}, rays_left).completed.size();
      if (completed > 0) completed_per_round.push_back(completed);
    }
    ASSERT_TRUE(renderer.finished()) << "target " << target_error;
    if (target_error == 0.0) {
      EXPECT_EQ(completed_per_round, std::vector<size_t>{grid.block_count()});
    } else {
      EXPECT_GT(completed_per_round.size(), 1u) << "blocks go as they meet their share";
    }
  }
}

// With spp <= 4 the pilot takes every sample: the frame renders as fixed.
TEST(Adaptive, NothingAdaptsWhereThePilotTakesEverySample) {
  RenderParams p;
  p.pilot = PilotMethod::kSnr;
  for (uint32_t spp : {1u, 2u, 4u}) {
    p.spp = spp;
    EXPECT_EQ(effective_pilot(p), PilotMethod::kOff) << spp;
  }
  for (uint32_t spp : {5u, 64u}) {
    p.spp = spp;
    EXPECT_EQ(effective_pilot(p), PilotMethod::kSnr) << spp;
    EXPECT_LT(pilot_samples(spp), spp);
  }
  p.pilot = PilotMethod::kOff;
  EXPECT_EQ(effective_pilot(p), PilotMethod::kOff);
}

// A frame takes exactly spp per pixel where nothing adapts and no clock cuts it.
TEST(Adaptive, EveryPixelTakesSppWithoutAStopOrATimeLimit) {
  RenderParams p;
  p.spp = 64;
  p.pilot = PilotMethod::kOff;
  EXPECT_TRUE(every_pixel_takes_spp(p));
  p.time_limit = 2.0;
  EXPECT_FALSE(every_pixel_takes_spp(p)) << "the clock may cut a fixed frame short";
  p.time_limit = 0.0;
  for (PilotMethod method : {PilotMethod::kSnr, PilotMethod::kContrast, PilotMethod::kInterval,
                             PilotMethod::kHalfBuffer}) {
    p.pilot = method;
    p.spp = 64;
    EXPECT_FALSE(every_pixel_takes_spp(p)) << static_cast<int>(method);
    p.spp = 4;
    EXPECT_TRUE(every_pixel_takes_spp(p)) << "the pilot takes every sample";
  }
}

}  // namespace
}  // namespace dtracer
