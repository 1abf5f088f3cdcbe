// Adaptive sampling (thesis §3.3, §4.4, §5.4), as pure functions of a
// block's or a pixel's own samples, so that without a time limit the image
// does not depend on the client count.
//
// Every statistic here is of stop values, clamp(L / stop_range) per channel:
// RenderParams::stop_range, not the display's range, which only maps the
// image for the viewer and the 8-bit files.
// Phase 1 (pilot): every pixel of a block takes `pilot_samples`; for kSnr
// and kContrast the block's metric (inverse SNR sigma/mu, or contrast
// max - min, of stop values) is normalized against the worst block of the
// frame to the maximum spp (thesis eq. 4.4): that is the block's minimum.
// kInterval and kHalfBuffer set no minimum beyond the pilot.
// Phase 2: past its minimum, and never on its pilot alone (stop_minimum), a
// pixel stops once the Student-t confidence interval of its stop value maps
// to less than sqrt(n / spp) 8-bit sRGB levels (kSnr, kContrast, kInterval;
// see ci_tolerance_levels), or Cycles' half-buffer error, filtered over the
// pixel's 3x3 neighbourhood, falls below its threshold (kHalfBuffer).
// Between two tests a pixel takes next_samples: half the way to where its
// interval predicts the stop, at least round_samples.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <span>
#include <vector>

#include "core/frame/render_params.h"
#include "core/util/srgb.h"

namespace dtracer {

// Pilot samples per pixel for a maximum of `spp`.
uint32_t pilot_samples(uint32_t spp);
// Samples added to each unconverged pixel per round after the pilot.
uint32_t round_samples(uint32_t spp);
// The fewest samples a pixel of a block with eq. 4.4 minimum `minimum` may
// stop at: the minimum, and at least twice the pilot, so that no block stops
// on the samples that only measured its metric.
uint32_t stop_minimum(uint32_t minimum, uint32_t spp);
// Whether the method needs the frame's worst block (a server round trip).
bool needs_block_minima(PilotMethod method);
// Whether the method stops on the Student-t interval (so `confidence` applies).
bool uses_confidence_interval(PilotMethod method);
// The method a frame really renders with: kOff where the pilot already
// takes every sample (spp <= 4), since nothing is left to adapt and the
// pilot round trip would only cost time.
PilotMethod effective_pilot(const RenderParams& params);
// Whether every pixel of the frame takes exactly `spp` samples: no adaptive
// stop and no time limit. Such a frame renders block after block, without
// rounds, and may order its samples for a whole spp (sample_sequence).
bool every_pixel_takes_spp(const RenderParams& params);

// The block's metric from its pilot samples' grey stop value (mean of
// the three stop values), given per pixel as (sum, sum of squares, count).
struct PilotPixel {
  double sum = 0.0, sum_sq = 0.0;
  uint32_t count = 0;
};
double block_metric(PilotMethod method, std::span<const PilotPixel> pixels);

// Eq. 4.4: minimum_b = ceil(spp * metric_b / max metric), at least the pilot.
std::vector<uint32_t> block_minima(std::span<const double> metrics, uint32_t spp);

// Running statistics of one pixel.
struct PixelEstimate {
  glm::vec3 radiance_sum{0.0f};  // linear, for the output mean
  glm::dvec3 display_sum{0.0};   // of display_fraction(L, stop_range) per channel
  glm::dvec3 display_sum_sq{0.0};
  glm::dvec3 even_display_sum{0.0};          // samples 0, 2, 4, ... (half-buffer A)
  double grey_sum = 0.0, grey_sum_sq = 0.0;  // of the mean of the three stop values
  uint32_t count = 0;
  // sample_variance's result at `variance_count` samples: the stop judges
  // each pixel's variance for nine neighbourhoods per round.
  mutable glm::dvec3 variance{0.0};
  mutable uint32_t variance_count = 0;

  void add(const glm::vec3& radiance, float stop_range, uint32_t sample_index);
  glm::vec3 mean() const { return count ? radiance_sum / float(count) : glm::vec3(0.0f); }
};

// A block's pixels, row-major, `width` to a row.
struct BlockPixels {
  std::span<const PixelEstimate> pixels;
  uint32_t width = 0;
  // With a target error: each pixel's estimated variance of its mean
  // (core/frame/error_estimate.h) and the block's error_deviation.
  std::span<const float> variance = {};
  double deviation = 0.0;
};

// --target-error E. Spending n_i samples on pixel i whose samples deviate by
// s_i, a block's squared error sum_i s_i^2 / n_i is least for its samples
// when n_i ~ s_i (the allocation ci_tolerance_levels aims at), and equals
// E^2 per pixel once n_i = s_i * mean(s) / E^2. So a pixel stops once its
// variance of the mean V_i = s_i^2 / n_i is within E^2 * s_i / mean(s): the
// block then meets E on the mean, and so does the frame. Everything is of
// the block's own samples, so the image does not depend on the client count.
// s_i = sqrt(n_i * V_i), from the estimate that knows the sampler's strata.
double error_deviation(std::span<const float> variance, std::span<const PixelEstimate> pixels);
// V_i over its stop: below 1 the pixel has met its share; like
// interval_excess, a pixel would stop near n * excess samples.
double target_excess(double variance, uint32_t n, double deviation, double target);

// Student-t quantile t_{(1+level)/2, n-1} (Boost.Math).
double student_t_quantile(double level, uint32_t n);
// How many 8-bit levels the interval of a pixel of n samples may span:
// sqrt(n / spp), one at the maximum. Stopping once the variance of the mean
// is below a budget proportional to n gives n proportional to the samples'
// standard deviation, the allocation of least total squared error for a
// given number of samples (a budget fixed in n, as one level, gives every
// pixel the same error and spends too much on the noisiest ones).
double ci_tolerance_levels(uint32_t n, uint32_t spp);
// The stopping rules; both require n >= minimum. The CI uses, per channel,
// the larger of the pixel's own sample variance and `pooled_variance` (the
// mean over its neighbourhood, or 0 for its own alone), and stops once the
// interval spans less than `levels` 8-bit levels.
bool confidence_interval_converged(const PixelEstimate& p, double level, uint32_t minimum,
                                   double levels = 1.0,
                                   const glm::dvec3& pooled_variance = glm::dvec3(0.0));
// How far the interval is from the stop: the largest, over channels, of the
// 8-bit levels it spans over the `levels` it may span (below 1: stopped).
double interval_excess(const PixelEstimate& p, double level, double levels,
                       const glm::dvec3& pooled_variance);
// A pixel's sample variance of its stop values, per channel (0 below two samples).
glm::dvec3 sample_variance(const PixelEstimate& p);
// The mean sample variance of the pixel's 3x3 neighbourhood within its block
// (pixels of at least two samples). One pixel's variance from a few samples is
// itself noisy; its neighbours' are mostly of the same surface.
glm::dvec3 neighbourhood_variance(BlockPixels block, uint32_t pixel);
inline constexpr double kHalfBufferThreshold = 0.01;  // Cycles' default noise threshold
// Cycles' error: |A - B| summed over channels, relative to the square root of
// the brightness, A and B the means of the even and the odd samples; infinite
// before two samples.
double half_buffer_error(const PixelEstimate& p);
// The largest half-buffer error of the pixel's 3x3 neighbourhood within its
// block is below the threshold. As Cycles filters its error: one pixel whose
// two halves agree by chance does not stop alone. Within the block, so that
// the image does not depend on which client renders which block.
bool half_buffer_converged(BlockPixels block, uint32_t pixel, uint32_t minimum);
// The samples a pixel takes before it is judged again: 0 once it has
// stopped; below its minimum, what it lacks; else a round (see next_round_samples).
uint32_t next_samples(BlockPixels block, uint32_t pixel, const RenderParams& params,
                      uint32_t minimum);
// A pixel of n samples whose interval spans `excess` times what it may stop
// at would stop near n * excess samples (the interval narrows as 1/sqrt(n)
// and its budget widens as sqrt(n)). Its next round goes half the way there,
// at least round_samples and at most to the maximum: a pixel is judged a few
// times instead of once per round_samples, and overshoots its stop by a
// fraction of a round. Under a time limit every round is round_samples, so
// that a cut leaves no block far behind.
uint32_t next_round_samples(uint32_t n, double excess, const RenderParams& params);

}  // namespace dtracer
