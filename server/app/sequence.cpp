#include "server/app/sequence.h"

#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "core/image/image_io.h"
#include "core/util/error.h"
#include "server/app/background_writer.h"

namespace dtracer {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string clock_text(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char text[32];
  std::snprintf(text, sizeof text, "%02ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  return text;
}

// One line on stderr: redrawn in place on a terminal (at most 10 times a
// second, from whichever thread reports), a plain line per frame otherwise.
class Progress {
 public:
  // frames 0: real time, whose count is not known in advance; the sequence
  // lasts path_seconds of wall time, so that is what its ETA counts down.
  Progress(size_t frames, RenderServer& server, double path_seconds = 0.0)
      : frames_(frames),
        path_seconds_(path_seconds),
        server_(server),
        tty_(isatty(STDERR_FILENO) == 1),
        start_(Clock::now()) {}

  // A real-time sequence's line, redrawn in place, ends when the sequence
  // does (a counted one ends at its last frame).
  ~Progress() {
    if (tty_ && frames_ == 0 && frames_done_ > 0) std::cerr << "\n";
  }

  // Called on the main thread; block_done runs on the network thread under
  // the server's frame lock, so it must not ask the server anything.
  void frame_started(uint32_t blocks) {
    const size_t clients = server_.clients().size();
    std::lock_guard<std::mutex> lock(mutex_);
    blocks_total_ = blocks;
    blocks_done_ = 0;
    clients_ = clients;
    estimated_pixels_ = 0;
    variance_sum_ = 0.0;
  }

  // A block's camera samples, and over its pixels of two samples or more,
  // their count and the sum of their estimated variances of the mean.
  void block_done(uint64_t samples, uint64_t estimated_pixels, double variance_sum) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++blocks_done_;
    samples_ += samples;
    estimated_pixels_ += estimated_pixels;
    variance_sum_ += variance_sum;
    if (tty_ && Clock::now() - last_draw_ > std::chrono::milliseconds(100)) draw();
  }

  void frame_done(const SequenceFrame& frame, double seconds) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_done_;
    if (tty_) {
      draw();
      if (frames_done_ == frames_) std::cerr << "\n";
    } else {
      std::cerr << "dtracer_server: frame " << frame.index << " (" << count_text() << ") in "
                << seconds << " s, " << clients_ << " client(s), " << rate()
                << " samples/s, estimated RMSE " << rmse_text() << ", ETA " << clock_text(eta())
                << "\n";
    }
  }

  void frame_skipped() {
    std::lock_guard<std::mutex> lock(mutex_);
    ++frames_done_;
    ++skipped_;
  }

 private:
  double rate() const { return samples_ / std::max(1e-9, seconds_since(start_)); }
  // Of the current frame's blocks so far (core/frame/error_estimate.h).
  std::string rmse_text() const {
    if (estimated_pixels_ == 0) return "n/a (one sample per pixel)";
    std::ostringstream text;
    text << std::setprecision(4) << std::sqrt(variance_sum_ / double(estimated_pixels_));
    return text.str();
  }
  std::string count_text() const {
    return std::to_string(frames_done_) + (frames_ > 0 ? "/" + std::to_string(frames_) : "");
  }
  double eta() const {
    if (frames_ == 0) return path_seconds_ - seconds_since(start_);
    const size_t rendered = frames_done_ - skipped_;
    if (rendered == 0) return 0.0;
    return seconds_since(start_) / rendered * double(frames_ - frames_done_);
  }
  void draw() {
    last_draw_ = Clock::now();
    std::ostringstream line;
    line << "\r[frames " << count_text() << "] [blocks " << blocks_done_ << "/" << blocks_total_
         << "] [clients " << clients_ << "] [RMSE~ " << rmse_text() << "] "
         << static_cast<uint64_t>(rate()) << " samples/s  ETA " << clock_text(eta()) << "   ";
    std::cerr << line.str() << std::flush;
  }

  const size_t frames_;  // 0: real time
  const double path_seconds_;
  RenderServer& server_;
  const bool tty_;
  const Clock::time_point start_;
  std::mutex mutex_;
  size_t frames_done_ = 0, skipped_ = 0;
  uint32_t blocks_total_ = 0, blocks_done_ = 0;
  size_t clients_ = 0;
  double samples_ = 0.0;
  uint64_t estimated_pixels_ = 0;
  double variance_sum_ = 0.0;
  Clock::time_point last_draw_{};
};

bool all_exist(const std::vector<std::filesystem::path>& files) {
  for (const auto& f : files) {
    if (!std::filesystem::exists(f)) return false;
  }
  return true;
}

std::vector<std::filesystem::path> files_of(const ServerCommand& command, uint32_t index) {
  std::vector<std::filesystem::path> files;
  for (const auto& pattern : command.outputs) files.push_back(frame_file(pattern, index));
  return files;
}

FrameImage render_one(RenderServer& server, RenderParams params, const CameraView& camera,
                      Progress& progress) {
  params.camera = camera;
  progress.frame_started(block_grid(params).block_count());
  return server.render_frame(params, [&progress](const Block& block, const FrameImage& image) {
    uint64_t samples = 0, estimated = 0;
    double variance = 0.0;
    for (uint32_t y = block.y; y < block.y + block.height; ++y) {
      for (uint32_t x = block.x; x < block.x + block.width; ++x) {
        const size_t i = size_t{y} * image.width() + x;
        samples += image.samples()[i];
        if (image.samples()[i] < 2) continue;
        ++estimated;
        variance += image.variance()[i];
      }
    }
    progress.block_done(samples, estimated, variance);
  });
}

void write_all(const std::vector<std::filesystem::path>& files, const FrameImage& image,
               float range) {
  for (const auto& file : files) {
    if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
    write_image(file, image, range);
  }
}

// A sequence's frames are written on a thread of their own while the next
// frame renders: a farm's clients would otherwise wait for each frame's
// encoding and writing (a 640x480 BMP: about 3 ms, a tenth of a frame at 30
// frames/s). One write at a time, so at most one finished frame waits in
// memory; a write's error stops the sequence at the next frame or the end.
//
// The writing thread runs at nice 10. Its write of frame k begins at the
// very moment frame k + 1's RENDER must go out, and at normal priority it
// took the core that the server's network thread or a local client was
// woken on, and they waited out its 3 ms (docs/performance.md, the Whitted
// animation). At nice 10 a woken thread preempts it, and it still has about
// a tenth of a core when local clients keep both busy: time enough to finish
// within the next frame, so that the next write() does not make the clients
// wait.
class FrameWriter {
 public:
  explicit FrameWriter(float range) : range_(range) {}
  void write(std::vector<std::filesystem::path> files, FrameImage image) {
    finish();  // the last frame's error stops the sequence before this one is written
    writer_.post([files = std::move(files), image = std::move(image),
                  range = range_] { write_all(files, image, range); },
                 "");
  }
  void finish() {
    writer_.wait_idle();
    throw_errors();
  }

 private:
  void throw_errors() {
    for (const WriteResult& result : writer_.take_results()) {
      if (result.error) throw std::runtime_error(result.message);
    }
  }

  float range_;
  BackgroundWriter writer_{{.nice = 10}};  // write() waits for the frame before
};

}  // namespace

std::vector<SequenceFrame> plan_sequence(const CameraPath& path, ServerCommand::Mode mode,
                                         double fps, const glm::vec3& up) {
  std::vector<SequenceFrame> frames;
  if (mode == ServerCommand::Mode::kFrames) {
    for (const ControlPoint& point : path.points) {
      frames.push_back({static_cast<uint32_t>(frames.size()),
                        {point.position, point.target, up, point.fov_degrees}});
    }
    return frames;
  }
  // Frame k shows time start + k / fps; a hair of slack keeps the end frame
  // when (end - start) * fps is a whole number rounded down in floating point.
  const double span = path.end() - path.start();
  const auto count = static_cast<uint32_t>(std::floor(span * fps + 1e-9)) + 1;
  for (uint32_t k = 0; k < count; ++k) {
    frames.push_back({k, camera_at(path, path.start() + k / fps, up)});
  }
  return frames;
}

std::filesystem::path frame_file(const std::filesystem::path& pattern, uint32_t index) {
  const std::string text = pattern.string();
  const size_t percent = text.find('%');
  if (percent == std::string::npos) return pattern;
  size_t end = percent + 1;
  while (end < text.size() && std::isdigit(static_cast<unsigned char>(text[end]))) ++end;
  if (end >= text.size() || text[end] != 'd' || text.find('%', end) != std::string::npos) {
    throw InputError(text + ": the only % conversion an output name may hold is one %d (e.g. %04d)");
  }
  const std::string width = text.substr(percent + 1, end - percent - 1);
  char number[32];
  std::snprintf(number, sizeof number, ("%" + width + "u").c_str(), index);
  return text.substr(0, percent) + number + text.substr(end + 1);
}

int run_headless(const ServerCommand& command, RenderServer& server, const RenderParams& params) {
  if (!command.camera_path) {
    Progress progress(1, server);
    const auto start = Clock::now();
    const FrameImage image = render_one(server, params, params.camera, progress);
    progress.frame_done({0, params.camera}, seconds_since(start));
    write_all(files_of(command, 0), image, params.range);
    for (const auto& file : files_of(command, 0)) {
      std::cerr << "dtracer_server: wrote " << file.string() << "\n";
    }
    return 0;
  }
  const CameraPath path = load_camera_path(*command.camera_path);
  if (path.points.empty()) throw InputError(command.camera_path->string() + ": no control points");
  const glm::vec3 up = params.camera.up;
  if (command.mode == ServerCommand::Mode::kRealtime) {
    // Real time: each frame shows the path at the wall-clock time it starts,
    // so a slow farm skips through the path rather than falling behind.
    Progress progress(0, server, path.end() - path.start());
    FrameWriter writer(params.range);
    const auto start = Clock::now();
    uint32_t index = 0;
    for (double t = 0.0; t <= path.end() - path.start(); t = seconds_since(start), ++index) {
      const auto frame_start = Clock::now();
      const SequenceFrame frame{index, camera_at(path, path.start() + t, up)};
      writer.write(files_of(command, index), render_one(server, params, frame.camera, progress));
      progress.frame_done(frame, seconds_since(frame_start));
    }
    writer.finish();
    return 0;
  }
  const std::vector<SequenceFrame> frames = plan_sequence(path, command.mode, command.fps, up);
  Progress progress(frames.size(), server);
  FrameWriter writer(params.range);
  size_t skipped = 0;
  for (const SequenceFrame& frame : frames) {
    const std::vector<std::filesystem::path> files = files_of(command, frame.index);
    if (command.resume && all_exist(files)) {
      progress.frame_skipped();
      ++skipped;
      continue;
    }
    const auto frame_start = Clock::now();
    writer.write(files, render_one(server, params, frame.camera, progress));
    progress.frame_done(frame, seconds_since(frame_start));
  }
  writer.finish();
  if (skipped > 0) {
    std::cerr << "dtracer_server: " << skipped << " of " << frames.size()
              << " frame(s) already on disk, skipped (--resume)\n";
  }
  return 0;
}

}  // namespace dtracer
