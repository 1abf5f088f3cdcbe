#include "server/display/frames.h"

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

void FrameDriver::begin(const RenderParams& params, bool preview) {
  params_ = params;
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
    shown_.set_block(copy.block, copy.pixels);
    upload(copy.block, copy.pixels.rgb.data());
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
