// How long the UI thread is busy per UI frame (from waking up to the buffer
// swap): the user's measure of responsiveness. The longest one while a frame
// renders is what docs/gui.md reports; the first two UI frames (shader and
// font-atlas setup) are left out.
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>

namespace dtracer {

class UiTiming {
 public:
  void record(double milliseconds, bool rendering) {
    last_ms_ = milliseconds;
    if (++frames_ <= kWarmupFrames || !rendering) return;
    max_ms_ = std::max(max_ms_, milliseconds);
    sum_ms_ += milliseconds;
    ++rendering_frames_;
    slow_frames_ += milliseconds > kSlowMs;
  }

  double last_ms() const { return last_ms_; }
  double max_ms() const { return max_ms_; }  // while rendering
  double mean_ms() const { return rendering_frames_ ? sum_ms_ / double(rendering_frames_) : 0.0; }
  uint64_t rendering_frames() const { return rendering_frames_; }
  uint64_t slow_frames() const { return slow_frames_; }  // over 50 ms while rendering

 private:
  static constexpr uint64_t kWarmupFrames = 2;
  static constexpr double kSlowMs = 50.0;  // the responsiveness target
  double last_ms_ = 0.0, max_ms_ = 0.0, sum_ms_ = 0.0;
  uint64_t frames_ = 0, rendering_frames_ = 0, slow_frames_ = 0;
};

// The previews of one spell of moving (from the first preview begun to the
// refined frame that follows): how many completed and over how long, i.e. the
// frame rate the user sees while the camera moves.
class PreviewRate {
 public:
  struct Spell {
    uint32_t complete = 0;
    double seconds = 0.0;  // first preview begun to the last one complete
    double per_second() const { return seconds > 0.0 ? double(complete) / seconds : 0.0; }
  };

  void began(double now) {
    if (moving_) return;
    moving_ = true;
    spell_ = {};
    first_begun_ = now;
  }
  void completed(double now) {
    if (!moving_) return;
    ++spell_.complete;
    spell_.seconds = now - first_begun_;
  }
  // A refined frame begins: the spell that ends, if one had a preview complete.
  std::optional<Spell> end() {
    const bool had = moving_ && spell_.complete > 0;
    moving_ = false;
    return had ? std::optional<Spell>(spell_) : std::nullopt;
  }

 private:
  bool moving_ = false;
  double first_begun_ = 0.0;
  Spell spell_;
};

}  // namespace dtracer
