// Hands finished blocks from the network thread to the UI thread. The network
// side copies a block's pixels out of the frame (it runs under the server's
// frame lock, so it must be quick) and pushes; the UI takes everything queued
// in one swap. The mutex is held only for a push_back or a swap.
#pragma once

#include <cstdint>
#include <functional>
#include <mutex>
#include <vector>

#include "core/frame/block_grid.h"
#include "core/frame/block_radiance.h"
#include "core/frame/frame_image.h"

namespace dtracer {

struct BlockCopy {
  uint64_t generation = 0;  // which begin() of the display it belongs to
  Block block;
  BlockRadiance pixels;  // block.width * block.height RGB triples and sample counts
};

// Copies `block`'s pixels out of `frame`.
BlockCopy copy_block(uint64_t generation, const Block& block, const FrameImage& frame);

class BlockQueue {
 public:
  // `wake` is called (under the queue's mutex, so close() can fence it off)
  // when a push finds the queue empty: one wake-up per batch, not per block.
  explicit BlockQueue(std::function<void()> wake = {}) : wake_(std::move(wake)) {}

  void push(BlockCopy block);
  std::vector<BlockCopy> take();
  // After close() pushes are dropped and `wake` is never called again: the
  // server may still deliver late blocks after the window is gone.
  void close();

 private:
  std::mutex mutex_;
  std::vector<BlockCopy> blocks_;
  std::function<void()> wake_;
  bool closed_ = false;
};

}  // namespace dtracer
