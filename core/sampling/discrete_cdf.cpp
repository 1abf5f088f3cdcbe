#include "core/sampling/discrete_cdf.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dtracer {
namespace {

constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;

}  // namespace

DiscreteCdf::DiscreteCdf(std::span<const float> weights) : cdf_(weights.size() + 1, 0.0f) {
  // Sums in double: a million triangles summed in float would drift by ~1e-3.
  double total = 0.0;
  for (const float w : weights) {
    if (!(w >= 0.0f) || !std::isfinite(w)) throw std::invalid_argument("DiscreteCdf: bad weight");
    total += w;
  }
  if (!(total > 0.0)) throw std::invalid_argument("DiscreteCdf: weights sum to zero");
  double prefix = 0.0;
  for (size_t i = 0; i < weights.size(); ++i) {
    prefix += weights[i];
    cdf_[i + 1] = static_cast<float>(prefix / total);
  }
  cdf_.back() = 1.0f;
}

DiscreteCdf::Sample DiscreteCdf::sample(float u) const {
  u = std::clamp(u, 0.0f, kOneMinusEpsilon);
  // The last entry <= u starts the interval that holds u; it is never empty.
  const auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
  const auto index = static_cast<uint32_t>(std::min<ptrdiff_t>(it - cdf_.begin() - 1, size() - 1));
  const float width = pmf(index);
  const float remapped = std::min((u - cdf_[index]) / width, kOneMinusEpsilon);
  return {index, width, remapped};
}

}  // namespace dtracer
