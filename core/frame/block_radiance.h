// One block's pixels as the render kernel produces them, the protocol ships
// them and the frame assembles them.
#pragma once

#include <cstdint>
#include <vector>

namespace dtracer {

struct BlockRadiance {
  std::vector<float> rgb;         // block pixels row-major, 3 floats each
  std::vector<uint32_t> samples;  // camera samples taken per pixel
  // Per pixel, the estimated variance of its mean summed over R, G, B
  // (core/frame/error_estimate.h); 0 without an estimate (under two samples).
  // Empty where the source has none (an image read without the channel).
  std::vector<float> variance;
};

}  // namespace dtracer
