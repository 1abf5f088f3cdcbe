// The display's side of frame rendering: starts frames on the RenderServer,
// collects their blocks from the network thread through a BlockQueue, keeps
// the image the window shows, and measures progress.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>

#include "core/frame/frame_image.h"
#include "core/frame/render_params.h"
#include "server/display/block_queue.h"
#include "server/farm/render_server.h"

namespace dtracer {

struct FrameStatus {
  uint64_t generation = 0;  // 0: no frame started yet
  bool preview = false;     // a cheap frame while the camera moves
  bool complete = false;
  uint32_t blocks_done = 0, block_count = 0;
  uint64_t samples = 0;  // camera samples in the blocks received so far
  double seconds = 0.0;  // since the frame began, or until it completed
  // Over the received pixels that have an estimate (two samples or more):
  // their count and the sum of their estimated variances of the mean.
  uint64_t estimated_pixels = 0;
  double variance_sum = 0.0;

  float progress() const { return block_count ? float(blocks_done) / float(block_count) : 0.0f; }
  double samples_per_second() const { return seconds > 0 ? double(samples) / seconds : 0.0; }
  // The estimated RMSE of the blocks so far (core/frame/error_estimate.h); NaN before any.
  double estimated_rmse() const {
    return estimated_pixels ? std::sqrt(variance_sum / double(estimated_pixels)) : std::nan("");
  }
};

// A block of a preview rendered at 1/scale of the width and height, as the
// full-size image shows it: every pixel repeated scale x scale times (the
// counts and variances too), clipped to `width` x `height`.
BlockCopy enlarged(const BlockCopy& copy, uint32_t scale, uint32_t width, uint32_t height);

class FrameDriver {
 public:
  // `wake` is called from the network thread when blocks wait in the queue.
  FrameDriver(RenderServer& server, uint32_t width, uint32_t height, std::function<void()> wake);
  ~FrameDriver();  // closes the queue: late blocks after this are dropped
  FrameDriver(const FrameDriver&) = delete;
  FrameDriver& operator=(const FrameDriver&) = delete;

  // Starts a frame; the one in progress is abandoned (the server drops its
  // late blocks, and so does drain()). A frame of `scale` > 1 (a coarse
  // preview) is 1/scale of the shown image's width and height.
  void begin(const RenderParams& params, bool preview, uint32_t scale = 1);

  // UI thread: moves the queued blocks of the current frame into shown() and
  // hands each to `upload`. Returns true if the current frame completed now.
  bool drain(const std::function<void(const Block&, const float*)>& upload);

  const FrameStatus& status() const { return status_; }
  const RenderParams& params() const { return params_; }  // of the current frame
  // What the window shows: the current frame's blocks over the earlier
  // frames' (so a new frame never flashes black); once status().complete, it
  // is exactly the current frame.
  const FrameImage& shown() const { return shown_; }

 private:
  RenderServer& server_;
  std::shared_ptr<BlockQueue> queue_;  // shared with the server's callback
  FrameImage shown_;
  RenderParams params_;
  uint32_t scale_ = 1;
  FrameStatus status_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace dtracer
