// The error a frame's pixels are expected to have, from their own samples:
// each pixel's variance of its mean, summed over R, G, B, is E|mean - truth|^2,
// its term of the squared RMSE of SCENE-CONVENTIONS.md (the root of the mean,
// over pixels, of the squared length of the RGB difference).
//
// The samples' variance over n is what independent samples would give, but a
// pixel's samples are an Owen-scrambled Sobol sequence: its error falls
// faster than 1/sqrt(n) (docs/accuracy.md: RMSE ~ spp^-0.68 on cornell), so
// sigma^2 / n overstates the error, twice over at 16 spp. The estimate
// therefore measures how the pixel's running mean moved over its last
// doublings: with P = 2^floor(log2 n), the two halves of the first P samples
// are each a scrambled net like the first P/2, so
//   E|M(P/2) - M(P)|^2 = MSE(P/2) - MSE(P)
// exactly, and if the error falls as a power law, MSE(P) = d0 / (rho - 1)
// with rho = d1 / d0 the ratio of the previous doubling's move (M(P/4) to
// M(P/2)) to the last; from P to n it falls as P / n, as independent samples
// would (the samples past a whole net stratify only in part: the cautious
// choice, for adaptive counts that are not powers of two). rho is pooled
// over the block (one pixel's moves are single draws) and held to 2..8 (the
// rate of independent samples, 1/n, to n^-3): below 2 it is noise, since
// scrambled nets never converge slower.
// One pixel's move is a noisy single draw, its sample variance is not, so
// each pixel reports its sigma^2 / n scaled by the block's ratio of the two
// sums: the block's total is the doubling estimate, spread over its pixels as
// their noise says. That sigma^2 is the mean over the pixel's 3x3
// neighbourhood in its block: an adaptive stop ends the pixels whose samples
// look calm, so a stopped pixel's own sigma^2 is biased low (on
// cornell-mirror its mirror paths had not found the light yet), while its
// neighbours' are of the same surface. With equal counts the pooling keeps
// the frame's total.
#pragma once

#include <array>
#include <cstdint>
#include <glm/vec3.hpp>
#include <span>
#include <vector>

namespace dtracer {

// Running sums of one pixel's samples, in sample-index order.
struct PixelMoments {
  glm::dvec3 sum{0.0};
  double sum_sq = 0.0;  // of |L|^2, summed over the channels
  // The sums when the count last reached P/4, P/2 and P, the powers of two.
  std::array<glm::dvec3, 3> at_power{};
  double sum_sq_at_power = 0.0;  // sum_sq when the count last reached P
  uint32_t count = 0;

  void add(const glm::vec3& radiance) {
    const glm::dvec3 l(radiance);
    sum += l;
    sum_sq += l.x * l.x + l.y * l.y + l.z * l.z;
    ++count;
    if ((count & (count - 1)) == 0) {
      at_power = {at_power[1], at_power[2], sum};
      sum_sq_at_power = sum_sq;
    }
  }
};

// sigma^2 / n summed over channels: the variance of the mean of n independent
// samples. 0 below two samples.
double independent_variance_of_mean(const PixelMoments& p);

// Each pixel's estimated variance of its mean, summed over R, G, B (see the
// top of this file), for a block of `width` pixels a row (0: each pixel
// alone). A pixel of fewer than two samples has no estimate: 0.
std::vector<float> variance_of_means(std::span<const PixelMoments> pixels, uint32_t width);

// How much faster than independent samples each pixel's error has been
// falling, for the time-limited allocation: over the pixel's 3x3
// neighbourhood in a block of `width` pixels a row (0: the pixel alone), the
// sum of the last doubling moves |M(P/2) - M(P)|^2 against the sum of what
// independent samples would move, sigma^2 / P (its expectation for them),
// sigma^2 from the same first P samples, so that a firefly past P moves
// neither. One pixel's move is a single noisy draw, hence the pooling; a
// ratio of sums, it reads the rate of the neighbourhood's noisiest pixels.
// Held to [1/64, 1]: a scrambled net converges no slower than independent
// samples beyond a constant, so above 1 is taken as noise, and a
// neighbourhood whose moves were tiny by chance keeps some share. 1 where no
// pixel of the neighbourhood has kLeastSamplesForARate samples (whose halves
// are nets of 16) or none of them varies.
inline constexpr uint32_t kLeastSamplesForARate = 32;
std::vector<double> doubling_ratios(std::span<const PixelMoments> pixels, uint32_t width);

// The frame's estimated RMSE: the root of the mean variance over the pixels
// that have an estimate (at least two samples). NaN when none has.
double estimated_rmse(std::span<const float> variance, std::span<const uint32_t> samples);

}  // namespace dtracer
