#include "server/display/animation.h"

namespace dtracer {

std::filesystem::path animation_file_name(const std::string& pattern, uint32_t index) {
  if (pattern.find('%') != std::string::npos) return frame_file(pattern, index);
  std::filesystem::path numbered(pattern);
  const std::string extension = numbered.extension().string();
  numbered.replace_extension();
  return frame_file(numbered.string() + "_%04d" + extension, index);
}

size_t AnimationPlayer::frame_count() const {
  if (path.points.empty() || mode == AnimationMode::kRealtime) return 0;
  return plan_sequence(path, mode, fps, {0, 0, 1}).size();
}

bool AnimationPlayer::play(double now, glm::vec3 up) {
  if (path.points.empty() || !(fps > 0)) return false;
  if (mode != AnimationMode::kRealtime) plan_ = plan_sequence(path, mode, fps, up);
  playing_ = true;
  rendering_ = false;
  next_ = 0;
  started_ = now;
  return true;
}

double AnimationPlayer::real_time(double now) {
  const double t = path.start() + (now - started_);
  if (t >= path.end()) {
    playing_ = false;
    return path.end();
  }
  return t;
}

std::optional<SequenceFrame> AnimationPlayer::next_frame() {
  if (!playing_ || rendering_ || mode == AnimationMode::kRealtime) return std::nullopt;
  if (next_ >= plan_.size()) {
    playing_ = false;
    return std::nullopt;
  }
  rendering_ = true;
  return plan_[next_];
}

void AnimationPlayer::frame_done() {
  rendering_ = false;
  if (++next_ >= plan_.size()) playing_ = false;
}

}  // namespace dtracer
