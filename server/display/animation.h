// The animation panel's model: a camera path being edited, and playing it
// back the three ways the headless farm renders one (server/app/sequence.h), with
// the same frames and file names, so a sequence tried in the window renders
// identically with --headless --path.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/scene/camera_path.h"
#include "server/app/sequence.h"
#include "server/app/server_cli.h"

namespace dtracer {

using AnimationMode = ServerCommand::Mode;  // kFrames, kAnimation, kRealtime

// frame_file() of the farm; a pattern without a number field gets "_%04d"
// before its extension, so that frames never overwrite each other. Throws
// InputError for a % conversion other than one %d.
std::filesystem::path animation_file_name(const std::string& pattern, uint32_t index);

class AnimationPlayer {
 public:
  CameraPath path;
  AnimationMode mode = AnimationMode::kFrames;
  double fps = 25.0;
  bool render_to_files = false;
  std::string file_pattern = "frames/frame_%04d.png";

  // Frames a play renders in the frame-by-frame modes (kFrames, kAnimation).
  size_t frame_count() const;

  bool playing() const { return playing_; }
  // Starts from the first frame (or the path's start). False on an empty path.
  bool play(double now, glm::vec3 up);
  void stop() { playing_ = false; }

  // kRealtime: the path time now; stops (at the last point's time) once past the end.
  double real_time(double now);

  // Frame by frame: the frame to render next, once; nullopt while it renders
  // or when not playing.
  std::optional<SequenceFrame> next_frame();
  // The frame next_frame() gave is done; moves on (stops after the last).
  void frame_done();
  size_t current_frame() const { return next_; }
  bool rendering() const { return playing_ && rendering_; }  // a next_frame() is due

 private:
  std::vector<SequenceFrame> plan_;
  bool playing_ = false;
  bool rendering_ = false;
  size_t next_ = 0;
  double started_ = 0.0;
};

}  // namespace dtracer
