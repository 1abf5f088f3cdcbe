// Picks an index with probability proportional to its weight, e.g. a
// triangle of an area light by its area, so that a uniform point on the
// chosen triangle is uniform over the whole light.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace dtracer {

class DiscreteCdf {
 public:
  struct Sample {
    uint32_t index;
    float pmf;         // probability that `index` is picked
    float remapped_u;  // u rescaled within the index's interval: uniform in [0, 1) again
  };

  // Weights must be finite and >= 0 with a positive sum (else std::invalid_argument).
  explicit DiscreteCdf(std::span<const float> weights);

  Sample sample(float u) const;
  float pmf(uint32_t index) const { return cdf_[index + 1] - cdf_[index]; }
  uint32_t size() const { return static_cast<uint32_t>(cdf_.size() - 1); }

 private:
  // size() + 1 entries: cdf_[0] = 0, cdf_.back() = 1. The pmf is the width of
  // an index's interval, which is exactly how often a uniform u picks it, so
  // estimators that divide by it stay unbiased even where rounding the sums
  // to float perturbs the weights. (A weight below ~6e-8 of the total can
  // round to an empty interval: never picked, and its pmf is 0 too.)
  std::vector<float> cdf_;
};

}  // namespace dtracer
