// The animation panel's model: a camera path being edited, and playing it
// back in one of three ways.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>

#include "core/camera_path.h"

namespace dtracer {

enum class AnimationMode : uint8_t {
  kControlPoints,  // one refined frame per control point
  kRealTime,       // the camera follows the path on the wall clock (preview frames)
  kAnimation,      // one refined frame every 1/fps seconds of path time
};

// "frames/f_%04d.png", 7 -> "frames/f_0007.png". Understands %d, %0Nd and
// %%; a pattern without a number field gets "_%04d" before its extension.
std::filesystem::path frame_file_name(const std::string& pattern, size_t index);

class AnimationPlayer {
 public:
  CameraPath path;
  AnimationMode mode = AnimationMode::kControlPoints;
  double fps = 24.0;
  bool render_to_files = false;
  std::string file_pattern = "frames/frame_%04d.png";

  // Frames a play produces in the frame-by-frame modes.
  size_t frame_count() const;
  // Path time of frame i in the frame-by-frame modes.
  double frame_time(size_t index) const;

  bool playing() const { return playing_; }
  // Starts from the first frame (or the path's start). False on an empty path.
  bool play(double now);
  void stop() { playing_ = false; }

  // Real time: where the camera is now; stops (and returns the last point's
  // time) once past the end.
  double real_time(double now);

  // Frame-by-frame: the frame to render next, once; nullopt while it renders
  // or when not playing.
  std::optional<size_t> next_frame();
  // The frame next_frame() gave is done; moves on (stops after the last).
  void frame_done();
  size_t current_frame() const { return next_; }
  bool rendering() const { return playing_ && rendering_; }  // a frame of next_frame() is due

 private:
  bool playing_ = false;
  bool rendering_ = false;
  size_t next_ = 0;
  double started_ = 0.0;
};

}  // namespace dtracer
