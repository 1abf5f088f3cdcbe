#include "server/display/frames.h"

#include <algorithm>

#include "core/protocol/protocol.h"

namespace dtracer {

FrameDriver::FrameDriver(RenderServer& server, uint32_t width, uint32_t height,
                         std::function<void()> wake)
    : server_(server),
      queue_(std::make_shared<BlockQueue>(std::move(wake))),
      shown_(width, height) {
  params_.width = width;
  params_.height = height;
}

FrameDriver::~FrameDriver() {
  queue_->close();
}

BlockCopy enlarged(const BlockCopy& copy, uint32_t scale, uint32_t width, uint32_t height) {
  const Block& small = copy.block;
  BlockCopy big{copy.generation, small, {}};
  big.block.x = small.x * scale;
  big.block.y = small.y * scale;
  big.block.width = std::min(small.width * scale, width - std::min(width, big.block.x));
  big.block.height = std::min(small.height * scale, height - std::min(height, big.block.y));
  const size_t pixels = big.block.pixel_count();
  const bool has_variance = !copy.pixels.variance.empty();
  big.pixels.rgb.resize(3 * pixels);
  big.pixels.samples.resize(pixels);
  if (has_variance) big.pixels.variance.resize(pixels);
  for (uint32_t y = 0; y < big.block.height; ++y) {
    for (uint32_t x = 0; x < big.block.width; ++x) {
      const size_t from = size_t{y / scale} * small.width + x / scale;
      const size_t to = size_t{y} * big.block.width + x;
      std::copy_n(copy.pixels.rgb.begin() + 3 * from, 3, big.pixels.rgb.begin() + 3 * to);
      big.pixels.samples[to] = copy.pixels.samples[from];
      if (has_variance) big.pixels.variance[to] = copy.pixels.variance[from];
    }
  }
  return big;
}

void FrameDriver::begin(const RenderParams& params, bool preview, uint32_t scale) {
  params_ = params;
  scale_ = std::max(scale, 1u);
  const uint64_t generation = status_.generation + 1;
  status_ = FrameStatus{};
  status_.generation = generation;
  status_.preview = preview;
  status_.block_count = block_grid(params).block_count();
  start_ = std::chrono::steady_clock::now();
  // The callback owns the queue, not `this`: the server may outlive us. The
  // generation is captured here rather than taken from begin_frame's id,
  // which a fast block could beat back to this thread.
  server_.begin_frame(params,
                      [queue = queue_, generation](const Block& block, const FrameImage& frame) {
                        queue->push(copy_block(generation, block, frame));
                      });
}

bool FrameDriver::drain(const std::function<void(const Block&, const float*)>& upload) {
  if (status_.generation == 0 || status_.complete) {
    queue_->take();  // stale blocks of abandoned frames
    return false;
  }
  for (const BlockCopy& copy : queue_->take()) {
    if (copy.generation != status_.generation) continue;
    // A full-size block is placed as it came; only a coarse preview's is copied.
    const BlockCopy big =
        scale_ > 1 ? enlarged(copy, scale_, shown_.width(), shown_.height()) : BlockCopy{};
    const BlockCopy& placed = scale_ > 1 ? big : copy;
    shown_.set_block(placed.block, placed.pixels);
    upload(placed.block, placed.pixels.rgb.data());
    ++status_.blocks_done;
    for (size_t i = 0; i < copy.pixels.samples.size(); ++i) {
      status_.samples += copy.pixels.samples[i];
      if (copy.pixels.samples[i] < 2) continue;
      ++status_.estimated_pixels;
      status_.variance_sum += copy.pixels.variance[i];
    }
  }
  status_.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  status_.complete = status_.blocks_done == status_.block_count;
  return status_.complete;
}

}  // namespace dtracer
