// Image blocks: BW x BH pixels, the last row/column clipped, numbered
// row-major from the top-left. Which client renders which block is the
// server's to decide (server/farm/block_scheduler.h); the protocol names
// blocks by their index.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace dtracer {

struct Block {
  uint32_t index = 0;
  uint32_t x = 0, y = 0;          // top-left pixel
  uint32_t width = 0, height = 0;  // clipped size
  uint32_t pixel_count() const { return width * height; }
};

class BlockGrid {
 public:
  BlockGrid(uint32_t image_width, uint32_t image_height, uint32_t block_width,
            uint32_t block_height)
      : image_width_(image_width),
        image_height_(image_height),
        block_width_(block_width),
        block_height_(block_height),
        columns_((image_width + block_width - 1) / block_width),
        rows_((image_height + block_height - 1) / block_height) {}

  uint32_t block_count() const { return columns_ * rows_; }

  Block block(uint32_t index) const {
    Block b;
    b.index = index;
    b.x = (index % columns_) * block_width_;
    b.y = (index / columns_) * block_height_;
    b.width = std::min(block_width_, image_width_ - b.x);
    b.height = std::min(block_height_, image_height_ - b.y);
    return b;
  }

  // Part `part` of the frame cut into `parts` interleaved shares: the blocks
  // b with b mod parts == part, in increasing order. Interleaved, so that
  // every share holds some of each region of the image and costs about the same.
  std::vector<uint32_t> interleaved_share(uint32_t parts, uint32_t part) const {
    std::vector<uint32_t> out;
    // In 64 bits: with parts near 2^32, b + parts would wrap around to a small block.
    for (uint64_t b = part; b < block_count(); b += parts) out.push_back(static_cast<uint32_t>(b));
    return out;
  }

 private:
  uint32_t image_width_, image_height_, block_width_, block_height_;
  uint32_t columns_, rows_;
};

// Calls visit(j) for each pixel j of pixel `pixel`'s 3x3 neighbourhood, itself
// included, row by row, within a block of `count` pixels `width` to a row
// (row-major): the neighbourhood the adaptive stops and the error estimate
// pool over, never past the block, so that a block's statistics are its own.
template <class Visit>
void for_each_neighbour(uint32_t width, size_t count, uint32_t pixel, Visit&& visit) {
  const uint32_t height = static_cast<uint32_t>(count / width);
  const uint32_t x = pixel % width, y = pixel / width;
  for (uint32_t ny = y > 0 ? y - 1 : 0; ny <= std::min(y + 1, height - 1); ++ny) {
    for (uint32_t nx = x > 0 ? x - 1 : 0; nx <= std::min(x + 1, width - 1); ++nx) {
      visit(ny * width + nx);
    }
  }
}

}  // namespace dtracer
