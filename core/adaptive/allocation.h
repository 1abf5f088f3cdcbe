// Where a time-limited frame spends the samples its time still allows.
//
// A frame with a time limit cannot wait for its pixels to stop: it has so
// many rays left, and wants from them the least squared error. A pixel of
// n_i samples whose samples deviate by s_i adds s_i^2 / n_i to the frame's
// squared error, and each of its samples costs c_i rays; for a given total
// cost sum_i c_i n_i that error is least at n_i = lambda * s_i / sqrt(c_i)
// (Lagrange). A round cannot take samples back, so it fills up towards that
// allocation: the pixels furthest below it first, until the round's rays are
// spent ("water filling"). Pixels with no deviation get nothing (the caller
// decides how small a deviation it lets a pixel have).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace dtracer {

struct AllocationPixel {
  double deviation = 0.0;  // s_i: of one sample, in any unit shared by the frame
  double cost = 1.0;       // c_i > 0: rays per sample
  uint32_t count = 0;      // n_i: samples taken
  uint32_t cap = 0;        // the most samples the pixel may have (the frame's maximum)
};

// The samples each pixel takes next, costing at most about `rays` in all
// (each pixel's share is rounded to the nearest sample): every pixel is
// brought up to min(cap, lambda * s_i / sqrt(c_i)) for the largest lambda
// the rays allow, and no pixel is taken past its cap.
std::vector<uint32_t> allocate_samples(std::span<const AllocationPixel> pixels, double rays);

}  // namespace dtracer
