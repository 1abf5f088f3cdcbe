#include "core/adaptive/adaptive.h"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <glm/geometric.hpp>
#include <limits>

#include "core/frame/block_grid.h"
#include "core/util/srgb.h"

namespace dtracer {

// A sixteenth of the maximum, 4..16 samples: enough for a block's metric,
// small enough that a time limit cuts rounds finely.
uint32_t pilot_samples(uint32_t spp) {
  return std::min(spp, std::clamp(spp / 16, 4u, 16u));
}
// A sixty-fourth of the maximum, 4..16 samples. A pixel stops at the first
// test past the count its noise needs, so the least round is what it may
// overshoot by (rounds of 16 at max 256 left pixels up to 15 samples past
// their need). Rounds of 4 cost nothing per ray (docs/accuracy.md §1, Rounds).
uint32_t round_samples(uint32_t spp) {
  return std::min(spp, std::clamp(spp / 64, 4u, 16u));
}

// Twice the pilot, not the pilot plus a round: with rounds of 4 a least stop
// of 20 left cornell's dim pixels at 20 samples and its 8-bit image 8 % noisier
// than fixed sampling's at the same spp, for 0.7 % of RMSE (docs/accuracy.md §1, Rounds).
uint32_t stop_minimum(uint32_t minimum, uint32_t spp) {
  return std::max(minimum, std::min(spp, 2 * pilot_samples(spp)));
}

bool uses_confidence_interval(PilotMethod method) {
  return method == PilotMethod::kSnr || method == PilotMethod::kContrast ||
         method == PilotMethod::kInterval;
}

bool needs_block_minima(PilotMethod method) {
  return method == PilotMethod::kSnr || method == PilotMethod::kContrast;
}

PilotMethod effective_pilot(const RenderParams& params) {
  return pilot_samples(params.spp) < params.spp ? params.pilot : PilotMethod::kOff;
}

bool every_pixel_takes_spp(const RenderParams& params) {
  return effective_pilot(params) == PilotMethod::kOff && params.time_limit <= 0.0;
}

double block_metric(PilotMethod method, std::span<const PilotPixel> pixels) {
  if (method == PilotMethod::kContrast) {
    double lo = 1.0, hi = 0.0;
    for (const PilotPixel& p : pixels) {
      if (p.count == 0) continue;
      const double mean = p.sum / p.count;
      lo = std::min(lo, mean);
      hi = std::max(hi, mean);
    }
    return hi > lo ? hi - lo : 0.0;
  }
  // Inverse SNR of all the block's pilot samples together.
  double sum = 0.0, sum_sq = 0.0, n = 0.0;
  for (const PilotPixel& p : pixels) {
    sum += p.sum;
    sum_sq += p.sum_sq;
    n += p.count;
  }
  if (n < 2.0 || sum <= 0.0) return 0.0;
  const double mean = sum / n;
  const double variance = std::max(0.0, (sum_sq - n * mean * mean) / (n - 1.0));
  return std::sqrt(variance) / mean;
}

std::vector<uint32_t> block_minima(std::span<const double> metrics, uint32_t spp) {
  const uint32_t pilot = pilot_samples(spp);
  const double worst = metrics.empty() ? 0.0 : *std::max_element(metrics.begin(), metrics.end());
  std::vector<uint32_t> minima;
  minima.reserve(metrics.size());
  for (double metric : metrics) {
    const double share = worst > 0.0 ? metric / worst : 0.0;
    const auto wanted = static_cast<uint32_t>(std::ceil(share * spp));
    minima.push_back(std::clamp(wanted, pilot, spp));
  }
  return minima;
}

void PixelEstimate::add(const glm::vec3& radiance, float stop_range, uint32_t sample_index) {
  radiance_sum += radiance;
  const glm::dvec3 v(display_fraction(radiance.x, stop_range),
                     display_fraction(radiance.y, stop_range),
                     display_fraction(radiance.z, stop_range));
  display_sum += v;
  display_sum_sq += v * v;
  if (sample_index % 2 == 0) even_display_sum += v;
  const double grey = (v.x + v.y + v.z) / 3.0;
  grey_sum += grey;
  grey_sum_sq += grey * grey;
  ++count;
}

// Boost's quantile costs microseconds, several camera samples' worth, and the
// stop asks it for the same (level, n) pixel after pixel: remember them.
double student_t_quantile(double level, uint32_t n) {
  thread_local double cached_level = -1.0;
  thread_local std::vector<double> by_n;
  if (level != cached_level) {
    cached_level = level;
    by_n.clear();
  }
  if (n < by_n.size() && by_n[n] > 0.0) return by_n[n];
  const boost::math::students_t distribution(static_cast<double>(n - 1));
  const double t =
      boost::math::quantile(boost::math::complement(distribution, (1.0 - level) / 2.0));
  if (n < (1u << 20)) {
    if (n >= by_n.size()) by_n.resize(n + 1, 0.0);
    by_n[n] = t;
  }
  return t;
}

double ci_tolerance_levels(uint32_t n, uint32_t spp) {
  return spp > 0 ? std::sqrt(std::min(1.0, double(n) / double(spp))) : 1.0;
}

glm::dvec3 sample_variance(const PixelEstimate& p) {
  if (p.count < 2) return glm::dvec3(0.0);
  if (p.variance_count == p.count) return p.variance;
  const double n = p.count;
  for (int c = 0; c < 3; ++c) {
    const double mean = p.display_sum[c] / n;
    p.variance[c] = std::max(0.0, (p.display_sum_sq[c] - n * mean * mean) / (n - 1.0));
  }
  p.variance_count = p.count;
  return p.variance;
}

glm::dvec3 neighbourhood_variance(BlockPixels block, uint32_t pixel) {
  glm::dvec3 sum(0.0);
  double count = 0.0;
  for_each_neighbour(block.width, block.pixels.size(), pixel, [&](uint32_t j) {
    const PixelEstimate& q = block.pixels[j];
    if (q.count < 2) return;
    sum += sample_variance(q);
    count += 1.0;
  });
  return count > 0.0 ? sum / count : glm::dvec3(0.0);
}

double interval_excess(const PixelEstimate& p, double level, double levels,
                       const glm::dvec3& pooled_variance) {
  if (p.count < 2) return std::numeric_limits<double>::infinity();
  const double n = p.count;
  const double t = student_t_quantile(level, p.count);
  const glm::dvec3 own = sample_variance(p);
  double widest = 0.0;
  for (int c = 0; c < 3; ++c) {
    const double mean = p.display_sum[c] / n;
    const double variance = std::max(own[c], pooled_variance[c]);
    const double half_width = t * std::sqrt(variance / n);
    const double lo = srgb_encode(static_cast<float>(std::max(0.0, mean - half_width)));
    const double hi = srgb_encode(static_cast<float>(std::min(1.0, mean + half_width)));
    widest = std::max(widest, hi - lo);
  }
  return widest * 255.0 / levels;
}

bool confidence_interval_converged(const PixelEstimate& p, double level, uint32_t minimum,
                                   double levels, const glm::dvec3& pooled_variance) {
  return p.count >= std::max(minimum, 2u) &&
         interval_excess(p, level, levels, pooled_variance) < 1.0;
}

double error_deviation(std::span<const float> variance, std::span<const PixelEstimate> pixels) {
  double sum = 0.0;
  size_t counted = 0;
  for (size_t i = 0; i < variance.size() && i < pixels.size(); ++i) {
    if (pixels[i].count < 2) continue;
    sum += std::sqrt(double(pixels[i].count) * double(variance[i]));
    ++counted;
  }
  return counted > 0 ? sum / double(counted) : 0.0;
}

double target_excess(double variance, uint32_t n, double deviation, double target) {
  if (variance <= 0.0) return 0.0;  // no noise seen (yet): nothing to stop for
  const double own_deviation = std::sqrt(double(n) * variance);
  return variance * deviation / (target * target * own_deviation);
}

uint32_t next_round_samples(uint32_t n, double excess, const RenderParams& params) {
  const uint32_t round = round_samples(params.spp);
  const uint32_t left = params.spp - std::min(n, params.spp);
  if (params.time_limit > 0.0) return std::min(round, left);
  // Near the maximum `left` may be below a round: min after max, not a clamp.
  const double halfway = std::ceil(0.5 * double(n) * (excess - 1.0));
  return static_cast<uint32_t>(std::min(std::max(halfway, double(round)), double(left)));
}

double half_buffer_error(const PixelEstimate& p) {
  if (p.count < 2) return std::numeric_limits<double>::infinity();
  // Samples 0..n-1: ceil(n/2) even ones. An odd count must not block the
  // stop: an odd pilot (spp 80: 5) would keep every count odd.
  const double even = (p.count + 1) / 2, odd = p.count / 2;
  const glm::dvec3 all = p.display_sum / double(p.count);
  const glm::dvec3 a = p.even_display_sum / even;
  const glm::dvec3 b = (p.display_sum - p.even_display_sum) / odd;
  const glm::dvec3 d = glm::abs(a - b);
  return (d.x + d.y + d.z) / std::sqrt(1e-4 + all.x + all.y + all.z);
}

bool half_buffer_converged(BlockPixels block, uint32_t pixel, uint32_t minimum) {
  if (block.pixels[pixel].count < std::max(minimum, 2u)) return false;
  bool converged = true;
  for_each_neighbour(block.width, block.pixels.size(), pixel, [&](uint32_t j) {
    converged = converged && half_buffer_error(block.pixels[j]) < kHalfBufferThreshold;
  });
  return converged;
}

uint32_t next_samples(BlockPixels block, uint32_t pixel, const RenderParams& params,
                      uint32_t minimum) {
  const PixelEstimate& p = block.pixels[pixel];
  if (p.count >= params.spp) return 0;
  // Below its minimum a pixel is not judged: it takes what it lacks.
  const uint32_t least = std::min(std::max(minimum, 2u), params.spp);
  if (p.count < least)
    return params.time_limit > 0.0 ? next_round_samples(p.count, 1.0, params) : least - p.count;
  if (params.target_error > 0.0 && params.pilot != PilotMethod::kOff) {
    const double excess =
        target_excess(block.variance[pixel], p.count, block.deviation, params.target_error);
    return excess < 1.0 ? 0 : next_round_samples(p.count, excess, params);
  }
  switch (params.pilot) {
    case PilotMethod::kOff:
      return next_round_samples(p.count, 1.0, params);
    case PilotMethod::kSnr:
    case PilotMethod::kContrast:
    case PilotMethod::kInterval: {
      const double excess =
          interval_excess(p, params.confidence, ci_tolerance_levels(p.count, params.spp),
                          neighbourhood_variance(block, pixel));
      return excess < 1.0 ? 0 : next_round_samples(p.count, excess, params);
    }
    case PilotMethod::kHalfBuffer:
      return half_buffer_converged(block, pixel, minimum)
                 ? 0
                 : next_round_samples(p.count, 1.0, params);
  }
  return 0;
}

}  // namespace dtracer
