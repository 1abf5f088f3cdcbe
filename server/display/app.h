// The display application: one UI thread running a loop of UI frames. Each
// frame drains the blocks the network thread queued into the texture, reads
// input, runs the GUI script and the animation, draws the panel, and decides
// whether a new render frame must begin (a move, a new setting) and at what
// quality. The RenderServer's network thread does all socket work.
#pragma once

#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "core/scene/scene.h"
#include "server/app/background_writer.h"
#include "server/display/animation.h"
#include "server/display/camera.h"
#include "server/display/export.h"
#include "server/display/frame_view.h"
#include "server/display/frames.h"
#include "server/display/input.h"
#include "server/display/interactive.h"
#include "server/display/panel.h"
#include "server/display/script.h"
#include "server/display/settings.h"
#include "server/display/timing.h"
#include "server/display/window.h"
#include "server/farm/render_server.h"

namespace dtracer {

class DisplayApp : public ScriptHost {
 public:
  // Opens the window (throws DisplayUnavailable).
  DisplayApp(const ServerCommand& command, const Scene& scene, RenderServer& server,
             const InteractiveOptions& options, std::vector<ScriptCommand> script,
             std::ostream& log);
  ~DisplayApp() override;

  // Until the window closes or the options say to stop; the exit code.
  int run();

  // ScriptHost
  bool settled() const override;
  void run(const ScriptCommand& command) override;

 private:
  void ui_frame();
  double wait_seconds() const;  // how long to sleep before the next UI frame
  void on_frame_complete();
  void poll_clients(double now);
  void run_script(double now);
  void apply(const UiActions& actions, double now);
  void update_animation(double now, bool user_moved);
  void schedule_frame(double now);
  // `pass_spp`: a refinement pass of the user's settings at that many spp.
  void begin_frame(bool preview, uint32_t pass_spp = 0);
  bool frame_settled() const;  // the frame asked for is complete, nothing changed since
  std::optional<uint32_t> refinement() const;  // the next pass's spp, if one is due
  bool screenshot_due() const;
  bool needs_redraw(double now, uint64_t ui_hash, bool screenshot) const;
  PixelRect image_clip() const;  // framebuffer pixels the image may use
  PixelRect image_rect() const;  // where the image goes in them
  void draw();
  void take_screenshots(bool option_due);
  void check_exit();

  bool run_camera_command(const ScriptCommand& command);     // false: not one
  bool run_animation_command(const ScriptCommand& command);  // false: not one

  // Actions shared by the panel, the shortcuts and the script.
  void save_frame(const std::filesystem::path& path);
  void add_point(double time);
  void save_path(const std::filesystem::path& path);
  void load_path(const std::filesystem::path& path);
  void toggle_play(double now);
  void take_sequence_options(const ServerCommand& command);
  void say(const std::string& text, bool error = false);
  void report_writes();

  const InteractiveOptions options_;
  std::ostream& log_;
  RenderServer& server_;
  std::string scene_name_;
  DisplayWindow window_;  // first: the GL objects below need its context
  FrameView view_;
  FrameDriver frames_;
  CameraController camera_;
  DisplaySettings settings_;
  ExportSettings exports_;
  AnimationPlayer animation_;
  AnimationEdit edit_;
  ScriptRunner script_;
  UiTiming timing_;
  // After the models: its jobs hold copies, not references. An animation
  // rendered to files posts a copy of each frame: with at most two pending, a
  // disk slower than the farm holds the animation back instead of filling
  // memory with frames (a 3840x2160 frame is 166 MB).
  BackgroundWriter writer_{{.max_pending = 2}};

  std::vector<ClientStatus> clients_;
  double clients_polled_ = -1.0;
  CameraView requested_camera_;     // the camera of the last begun frame
  RenderParams requested_settings_;  // the user's settings when it began
  uint32_t shown_spp_ = 0;           // spp of the last refined frame or pass begun
  CameraView previous_camera_;      // at the previous UI frame: did it just move?
  double last_move_ = -1.0;
  double last_ui_frame_ = 0.0;
  uint64_t animation_generation_ = 0;
  bool show_panel_ = true;
  PixelRect image_rect_;
  uint64_t drawn_ui_hash_ = 0;  // of the last redraw
  double last_redraw_ = -1.0;
  std::string message_;
  bool message_is_error_ = false;
  std::optional<std::filesystem::path> pending_screenshot_;
  bool option_screenshot_done_ = false;
  uint32_t refined_frames_ = 0;
  PreviewRate previews_;  // the preview frame rate of each spell of moving, for the log
  double last_preview_seconds_ = 0.0;  // how long the last complete preview took
  bool quit_ = false;
  int exit_code_ = 0;
};

}  // namespace dtracer
