#include "core/frame/frame_image.h"

#include <algorithm>
#include <stdexcept>

#include "core/frame/error_estimate.h"

namespace dtracer {

void FrameImage::set_block(const Block& block, const BlockRadiance& pixels) {
  if (pixels.rgb.size() != size_t{block.pixel_count()} * 3 ||
      pixels.samples.size() != block.pixel_count() ||
      (!pixels.variance.empty() && pixels.variance.size() != block.pixel_count())) {
    throw std::invalid_argument("block " + std::to_string(block.index) + " has the wrong size");
  }
  for (uint32_t row = 0; row < block.height; ++row) {
    const size_t src = size_t{row} * block.width;
    const size_t dst = size_t{block.y + row} * width_ + block.x;
    std::copy_n(pixels.rgb.begin() + 3 * src, 3 * block.width, rgb_.begin() + 3 * dst);
    std::copy_n(pixels.samples.begin() + src, block.width, samples_.begin() + dst);
    if (pixels.variance.empty()) {
      std::fill_n(variance_.begin() + dst, block.width, 0.0f);
    } else {
      std::copy_n(pixels.variance.begin() + src, block.width, variance_.begin() + dst);
    }
  }
}

double FrameImage::estimated_rmse() const {
  return dtracer::estimated_rmse(variance_, samples_);
}

}  // namespace dtracer
