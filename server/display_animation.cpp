#include "server/display_animation.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace dtracer {
namespace {

std::string padded(size_t value, int width) {
  std::string digits = std::to_string(value);
  if (int(digits.size()) < width) digits.insert(0, size_t(width) - digits.size(), '0');
  return digits;
}

}  // namespace

std::filesystem::path frame_file_name(const std::string& pattern, size_t index) {
  // Parsed by hand rather than handed to printf: the pattern is user text.
  std::string out;
  bool numbered = false;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    size_t j = i + 1;
    int width = 0;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) {
      width = std::min(width * 10 + (pattern[j] - '0'), 20);
      ++j;
    }
    if (j < pattern.size() && pattern[j] == 'd') {
      out += padded(index, width);
      numbered = true;
      i = j;
    } else {
      out += '%';  // not a number field: kept as written
    }
  }
  if (numbered) return out;
  std::filesystem::path path(out);
  const std::string extension = path.extension().string();
  path.replace_extension();
  return path.string() + "_" + padded(index, 4) + extension;
}

size_t AnimationPlayer::frame_count() const {
  if (path.points.empty()) return 0;
  if (mode == AnimationMode::kControlPoints) return path.points.size();
  const double duration = path.end() - path.start();
  return size_t(std::floor(duration * fps + 1e-9)) + 1;
}

double AnimationPlayer::frame_time(size_t index) const {
  if (mode == AnimationMode::kControlPoints) return path.points.at(index).time;
  return path.start() + double(index) / fps;
}

bool AnimationPlayer::play(double now) {
  if (path.points.empty() || !(fps > 0)) return false;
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

std::optional<size_t> AnimationPlayer::next_frame() {
  if (!playing_ || rendering_ || mode == AnimationMode::kRealTime) return std::nullopt;
  if (next_ >= frame_count()) {
    playing_ = false;
    return std::nullopt;
  }
  rendering_ = true;
  return next_;
}

void AnimationPlayer::frame_done() {
  rendering_ = false;
  if (++next_ >= frame_count()) playing_ = false;
}

}  // namespace dtracer
