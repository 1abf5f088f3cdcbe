#include "server/display/block_queue.h"

#include <algorithm>

namespace dtracer {

BlockCopy copy_block(uint64_t generation, const Block& block, const FrameImage& frame) {
  BlockCopy copy;
  copy.generation = generation;
  copy.block = block;
  std::vector<float>& rgb = copy.pixels.rgb;
  std::vector<uint32_t>& samples = copy.pixels.samples;
  std::vector<float>& variance = copy.pixels.variance;
  rgb.resize(size_t{block.pixel_count()} * 3);
  samples.resize(block.pixel_count());
  variance.resize(block.pixel_count());
  for (uint32_t row = 0; row < block.height; ++row) {
    const size_t from = size_t{block.y + row} * frame.width() + block.x;
    const size_t to = size_t{row} * block.width;
    std::copy_n(frame.rgb().begin() + from * 3, block.width * 3, rgb.begin() + to * 3);
    std::copy_n(frame.samples().begin() + from, block.width, samples.begin() + to);
    std::copy_n(frame.variance().begin() + from, block.width, variance.begin() + to);
  }
  return copy;
}

void BlockQueue::push(BlockCopy block) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return;
  blocks_.push_back(std::move(block));
  if (blocks_.size() == 1 && wake_) wake_();
}

std::vector<BlockCopy> BlockQueue::take() {
  std::vector<BlockCopy> taken;
  std::lock_guard<std::mutex> lock(mutex_);
  taken.swap(blocks_);
  return taken;
}

void BlockQueue::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  blocks_.clear();
}

}  // namespace dtracer
