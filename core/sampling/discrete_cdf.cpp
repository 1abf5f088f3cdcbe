#include "core/sampling/discrete_cdf.h"

#include <cmath>
#include <stdexcept>

#include "core/sampling/discrete_cdf_simd.h"

namespace dtracer {

DiscreteCdf::DiscreteCdf(std::span<const float> weights)
    : DiscreteCdf(std::vector<std::vector<float>>{{weights.begin(), weights.end()}}) {}

DiscreteCdf::DiscreteCdf(const std::vector<std::vector<float>>& distributions) {
  for (const std::vector<float>& weights : distributions) {
    // Sums in double: a million triangles summed in float would drift by ~1e-3.
    double total = 0.0;
    for (const float w : weights) {
      if (!(w >= 0.0f) || !std::isfinite(w)) throw std::invalid_argument("DiscreteCdf: bad weight");
      total += w;
    }
    if (!(total > 0.0)) throw std::invalid_argument("DiscreteCdf: weights sum to zero");
    begin_.push_back(static_cast<int32_t>(cdf_.size()));
    size_.push_back(static_cast<int32_t>(weights.size()));
    cdf_.push_back(0.0f);
    double prefix = 0.0;
    for (const float w : weights) {
      prefix += w;
      cdf_.push_back(static_cast<float>(prefix / total));
    }
    cdf_.back() = 1.0f;
  }
}

DiscreteCdf::Sample DiscreteCdf::sample(uint32_t distribution, float u) const {
  const CdfSampleLanes s = sample_cdf(
      table(), simd::hn::Set(simd::DI(), static_cast<int32_t>(distribution)), simd::splat(u));
  return {static_cast<uint32_t>(simd::hn::ExtractLane(s.index, 0)), simd::lane(s.pmf, 0),
          simd::lane(s.remapped_u, 0)};
}

}  // namespace dtracer
