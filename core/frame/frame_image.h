// A whole frame on the server: linear radiance, the sample count and the
// estimated variance of the mean per pixel, assembled from blocks as they
// come back.
#pragma once

#include <cstdint>
#include <vector>

#include "core/frame/block_grid.h"
#include "core/frame/block_radiance.h"

namespace dtracer {

class FrameImage {
 public:
  FrameImage(uint32_t width, uint32_t height)
      : width_(width),
        height_(height),
        rgb_(size_t{width} * height * 3, 0.0f),
        samples_(size_t{width} * height, 0),
        variance_(size_t{width} * height, 0.0f) {}

  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  const std::vector<float>& rgb() const { return rgb_; }
  const std::vector<uint32_t>& samples() const { return samples_; }
  const std::vector<float>& variance() const { return variance_; }
  // The estimated RMSE of the pixels set so far (error_estimate.h); NaN
  // while no pixel has two samples.
  double estimated_rmse() const;

  // Copies a block's pixels into place; sizes must match the block (an empty
  // variance leaves the block without an estimate: 0).
  void set_block(const Block& block, const BlockRadiance& pixels);

 private:
  uint32_t width_, height_;
  std::vector<float> rgb_;
  std::vector<uint32_t> samples_;
  std::vector<float> variance_;
};

}  // namespace dtracer
