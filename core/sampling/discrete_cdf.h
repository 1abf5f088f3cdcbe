// Picks an index with probability proportional to its weight, e.g. a
// triangle of an area light by its area, so that a uniform point on the
// chosen triangle is uniform over the whole light. One table holds several
// such distributions end to end (one per area light), so that a packet's lanes
// can each pick from their own in one vector search (discrete_cdf_simd.h,
// the one implementation: sample() here runs it on one lane).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace dtracer {

class DiscreteCdf {
 public:
  struct Sample {
    uint32_t index;    // within its distribution
    float pmf;         // probability that `index` is picked
    float remapped_u;  // u rescaled within the index's interval: uniform in [0, 1) again
  };

  DiscreteCdf() = default;  // no distributions
  // Weights must be finite and >= 0 with a positive sum in each distribution
  // (else std::invalid_argument). One distribution, number 0:
  explicit DiscreteCdf(std::span<const float> weights);
  // Distribution d draws from distributions[d].
  explicit DiscreteCdf(const std::vector<std::vector<float>>& distributions);

  Sample sample(uint32_t distribution, float u) const;
  Sample sample(float u) const { return sample(0, u); }
  float pmf(uint32_t distribution, uint32_t index) const {
    const int32_t at = begin_[distribution] + static_cast<int32_t>(index);
    return cdf_[at + 1] - cdf_[at];
  }
  float pmf(uint32_t index) const { return pmf(0, index); }
  uint32_t size(uint32_t distribution) const { return static_cast<uint32_t>(size_[distribution]); }
  uint32_t size() const { return size(0); }

  // What the vector search reads: distribution d's size(d) + 1 entries start
  // at cdf[begin[d]].
  struct Table {
    const float* cdf;
    const int32_t* begin;
    const int32_t* size;
  };
  Table table() const { return {cdf_.data(), begin_.data(), size_.data()}; }

 private:
  // Per distribution size + 1 entries, the first 0 and the last 1. The pmf
  // is the width of an index's interval, which is exactly how often a
  // uniform u picks it, so estimators that divide by it stay unbiased even
  // where rounding the sums to float perturbs the weights. (A weight below
  // ~6e-8 of the total can round to an empty interval: never picked, and
  // its pmf is 0 too.)
  std::vector<float> cdf_;
  std::vector<int32_t> begin_, size_;
};

}  // namespace dtracer
