#include "core/adaptive/allocation.h"

#include <algorithm>
#include <cmath>

namespace dtracer {
namespace {

double weight(const AllocationPixel& p) {
  return p.deviation / std::sqrt(p.cost);
}

// min(cap, lambda * w): the count the pixel is brought up to.
double level(const AllocationPixel& p, double lambda) {
  return std::min(double(p.cap), lambda * weight(p));
}

// The rays that bringing every pixel up to its level costs.
double spend(std::span<const AllocationPixel> pixels, double lambda) {
  double rays = 0.0;
  for (const AllocationPixel& p : pixels)
    rays += p.cost * std::max(0.0, level(p, lambda) - double(p.count));
  return rays;
}

}  // namespace

std::vector<uint32_t> allocate_samples(std::span<const AllocationPixel> pixels, double rays) {
  std::vector<uint32_t> next(pixels.size(), 0);
  // The level at which every pixel that has a deviation is at its cap.
  double full = 0.0;
  for (const AllocationPixel& p : pixels) {
    if (weight(p) > 0.0) full = std::max(full, double(p.cap) / weight(p));
  }
  if (rays <= 0.0 || full == 0.0) return next;
  double lambda = full;
  if (spend(pixels, full) > rays) {
    // spend() grows with lambda: bisect for the level the rays reach.
    double lo = 0.0, hi = full;
    for (int i = 0; i < 64 && hi - lo > 1e-9 * hi; ++i) {
      const double mid = 0.5 * (lo + hi);
      (spend(pixels, mid) > rays ? hi : lo) = mid;
    }
    lambda = lo;
  }
  for (size_t i = 0; i < pixels.size(); ++i) {
    const double more = level(pixels[i], lambda) - double(pixels[i].count);
    if (more > 0.0) next[i] = static_cast<uint32_t>(std::lround(more));
  }
  return next;
}

}  // namespace dtracer
