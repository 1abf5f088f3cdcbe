#include "core/frame/error_estimate.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "core/frame/block_grid.h"

namespace dtracer {

namespace {

double squared_length(const glm::dvec3& v) {
  return v.x * v.x + v.y * v.y + v.z * v.z;
}

// The last two doublings' moves of a pixel's running mean: d0 from M(P/2) to
// M(P), d1 from M(P/4) to M(P/2), P = 2^floor(log2 n) >= 4.
struct Moves {
  double d0 = 0.0, d1 = 0.0;
  double power = 0.0;  // P
};

Moves doubling_moves(const PixelMoments& p) {
  const double power = std::bit_floor(p.count);
  const glm::dvec3 quarter = p.at_power[0] / (power / 4);
  const glm::dvec3 half = p.at_power[1] / (power / 2);
  const glm::dvec3 whole = p.at_power[2] / power;
  return {squared_length(half - whole), squared_length(quarter - half), power};
}

constexpr double kLeastRatio = 2.0;  // independent samples: MSE ~ 1/n
constexpr double kMostRatio = 8.0;   // MSE ~ n^-3

}  // namespace

namespace {

// sigma^2 / n of n >= 2 samples whose sums are `sum` and `sum_sq`.
double variance_of_mean(const glm::dvec3& sum, double sum_sq, double n) {
  const double spread = sum_sq - squared_length(sum) / n;
  return std::max(0.0, spread / (n - 1.0) / n);
}

}  // namespace

double independent_variance_of_mean(const PixelMoments& p) {
  return p.count < 2 ? 0.0 : variance_of_mean(p.sum, p.sum_sq, p.count);
}

namespace {

// Each pixel's sample variance (sigma^2 of its samples, summed over the
// channels), pooled as the mean over its 3x3 neighbourhood within a block of
// `width` pixels a row (0: each pixel alone); pixels of under two samples
// count for nothing.
std::vector<double> pooled_sample_variance(std::span<const PixelMoments> pixels, uint32_t width) {
  std::vector<double> own(pixels.size(), 0.0);
  for (size_t i = 0; i < pixels.size(); ++i)
    own[i] = independent_variance_of_mean(pixels[i]) * pixels[i].count;
  if (width == 0) return own;
  std::vector<double> pooled(pixels.size(), 0.0);
  for (uint32_t i = 0; i < pixels.size(); ++i) {
    double sum = 0.0;
    int counted = 0;
    for_each_neighbour(width, pixels.size(), i, [&](uint32_t j) {
      if (pixels[j].count < 2) return;
      sum += own[j];
      ++counted;
    });
    pooled[i] = counted > 0 ? sum / counted : 0.0;
  }
  return pooled;
}

}  // namespace

std::vector<float> variance_of_means(std::span<const PixelMoments> pixels, uint32_t width) {
  double sum_d0 = 0.0, sum_d1 = 0.0;
  for (const PixelMoments& p : pixels) {
    if (p.count < 4) continue;
    const Moves m = doubling_moves(p);
    sum_d0 += m.d0;
    sum_d1 += m.d1;
  }
  const double ratio =
      sum_d0 > 0.0 ? std::clamp(sum_d1 / sum_d0, kLeastRatio, kMostRatio) : kLeastRatio;
  // The block's doubling estimate against its independent-samples one.
  double doubling = 0.0, independent = 0.0;
  bool any_doubled = false;
  for (const PixelMoments& p : pixels) {
    if (p.count < 4) continue;
    any_doubled = true;
    const Moves m = doubling_moves(p);
    // MSE(P) = d0 / (ratio - 1), carried to the n >= P taken as independent
    // samples would fall: samples past a whole net stratify only in part.
    doubling += m.d0 / (ratio - 1.0) * (m.power / p.count);
    independent += independent_variance_of_mean(p);
  }
  // Without pixels of four samples (or noise at all), sigma^2 / n as it is.
  const double scale = any_doubled && independent > 0.0 ? doubling / independent : 1.0;
  const std::vector<double> spread = pooled_sample_variance(pixels, width);
  std::vector<float> out;
  out.reserve(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const uint32_t n = pixels[i].count;
    out.push_back(n < 2 ? 0.0f : static_cast<float>(scale * spread[i] / n));
  }
  return out;
}

std::vector<double> doubling_ratios(std::span<const PixelMoments> pixels, uint32_t width) {
  constexpr double kLeast = 1.0 / 64.0, kMost = 1.0;
  // Each pixel's last move and what independent samples would move, once.
  std::vector<double> moved(pixels.size(), 0.0), independent(pixels.size(), 0.0);
  for (size_t i = 0; i < pixels.size(); ++i) {
    const PixelMoments& p = pixels[i];
    if (p.count < kLeastSamplesForARate) continue;
    const Moves m = doubling_moves(p);
    moved[i] = m.d0;
    independent[i] = variance_of_mean(p.at_power[2], p.sum_sq_at_power, m.power);
  }
  std::vector<double> out(pixels.size(), 1.0);
  for (uint32_t i = 0; i < pixels.size(); ++i) {
    double moved_sum = 0.0, independent_sum = 0.0;
    const auto add = [&](uint32_t j) {
      moved_sum += moved[j];
      independent_sum += independent[j];
    };
    if (width == 0)
      add(i);
    else
      for_each_neighbour(width, pixels.size(), i, add);
    if (independent_sum > 0.0) out[i] = std::clamp(moved_sum / independent_sum, kLeast, kMost);
  }
  return out;
}

double estimated_rmse(std::span<const float> variance, std::span<const uint32_t> samples) {
  double sum = 0.0;
  size_t counted = 0;
  for (size_t i = 0; i < variance.size() && i < samples.size(); ++i) {
    if (samples[i] < 2) continue;
    sum += variance[i];
    ++counted;
  }
  return counted > 0 ? std::sqrt(sum / double(counted)) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace dtracer
