#include "server/display/app.h"

#include <imgui.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>

#include "core/loader/scene_loader.h"
#include "core/util/error.h"
#include "server/display/gl.h"

namespace dtracer {
namespace {

constexpr float kPanelWidth = 420.0f;       // window units
constexpr double kSettleSeconds = 0.15;     // no move for this long: refine
constexpr double kClientPollSeconds = 0.5;  // clients() takes the server's lock
constexpr double kMovingFrameSeconds = 1.0 / 60.0;
constexpr double kRenderingFrameSeconds = 1.0 / 20.0;  // blocks arriving: leave the CPU to clients
// A time-limited frame's blocks all come at its limit (docs/accuracy.md §4):
// until then only the panel's clock moves, and under Xvfb a redraw at 20 Hz
// took 40 % of a core from the local clients (cornell at 10 s: 191 spp
// against 247 headless).
constexpr double kTimedFrameSeconds = 0.25;
constexpr double kIdleFrameSeconds = 0.5;              // input and blocks wake the loop anyway
constexpr double kRedrawSeconds = 0.5;                 // redraw anyway: repairs an exposed window

double now_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

bool same_camera(const CameraView& a, const CameraView& b) {
  return a.position == b.position && a.target == b.target && a.up == b.up &&
         a.vertical_fov_degrees == b.vertical_fov_degrees;
}

std::string describe(const RenderParams& p) {
  char text[160];
  if (p.algorithm == Algorithm::kRayTracing) {
    std::snprintf(text, sizeof text, "%ux%u, ray tracing depth %u, %u spp", p.width, p.height,
                  p.depth, p.spp);
  } else {
    std::snprintf(text, sizeof text, "%ux%u, path tracing %u bounces, %u spp", p.width, p.height,
                  p.bounces, p.spp);
  }
  return text;
}

float number(const ScriptCommand& c, size_t i) {
  return std::stof(c.args.at(i));
}

}  // namespace

DisplayApp::DisplayApp(const ServerCommand& command, const Scene& scene, RenderServer& server,
                       const InteractiveOptions& options, std::vector<ScriptCommand> script,
                       std::ostream& log)
    : options_(options),
      log_(log),
      server_(server),
      scene_name_(command.scene.filename().string()),
      window_(options.window_width, options.window_height, "dtracer: " + scene_name_),
      view_(command.params.width, command.params.height),
      frames_(server, command.params.width, command.params.height, &DisplayWindow::wake),
      camera_(initial_camera(scene, command.params.width, command.params.height),
              scene_size(scene)),
      script_(std::move(script)) {
  settings_.render = command.params;
  clamp_settings(settings_);
  take_sequence_options(command);
  previous_camera_ = camera_.camera();
  last_ui_frame_ = now_seconds();
}

DisplayApp::~DisplayApp() {
  writer_.wait_idle();  // a script's last export must be on disk when we exit
  report_writes();
  log_ << "dtracer_server: gui: longest UI frame while rendering " << timing_.max_ms()
       << " ms (mean " << timing_.mean_ms() << " ms, " << timing_.slow_frames() << " of "
       << timing_.rendering_frames() << " UI frames over 50 ms)\n";
}

int DisplayApp::run() {
  while (!quit_ && !window_.should_close()) {
    window_.wait_events(wait_seconds());
    const double start = now_seconds();
    ui_frame();
    const bool rendering = frames_.status().generation != 0 && !frames_.status().complete;
    timing_.record((now_seconds() - start) * 1000.0, rendering);
  }
  return exit_code_;
}

double DisplayApp::wait_seconds() const {
  const double now = now_seconds();
  const bool scripted_action = !script_.finished() && !script_.waiting_for_frame();
  const bool moving = now - last_move_ < 2 * kSettleSeconds || animation_.playing() ||
                      ImGui::IsAnyItemActive() || scripted_action;
  const bool rendering = !frames_.status().complete;
  const bool timed = frames_.params().time_limit > 0.0;
  const double period = moving               ? kMovingFrameSeconds
                        : rendering && timed ? kTimedFrameSeconds
                        : rendering          ? kRenderingFrameSeconds
                                             : kIdleFrameSeconds;
  return std::max(0.0, last_ui_frame_ + period - now);
}

void DisplayApp::ui_frame() {
  const double now = now_seconds();
  const double elapsed = now - last_ui_frame_;
  last_ui_frame_ = now;
  if (frames_.drain([this](const Block& b, const float* rgb) { view_.upload(b, rgb); })) {
    on_frame_complete();
  }
  poll_clients(now);
  report_writes();
  window_.begin_imgui_frame();
  UiActions actions;
  read_input(window_.handle(), elapsed, camera_, settings_, actions);
  run_script(now);
  if (show_panel_) {
    PanelModel model{settings_,   camera_,          exports_,         animation_,
                     edit_,       frames_.status(), clients_,         timing_,
                     scene_name_, message_,         message_is_error_};
    draw_panel(model, kPanelWidth, actions);
  }
  clamp_settings(settings_);
  apply(actions, now);
  update_animation(now,
                   actions.camera_moved_by_user || actions.reset_camera || actions.go_to_point);
  schedule_frame(now);
  const uint64_t ui_hash = window_.finish_imgui_frame();
  const bool option_screenshot = screenshot_due();
  // Software OpenGL pays for every pixel drawn: a UI frame that would show
  // the same picture is not drawn at all.
  if (needs_redraw(now, ui_hash, option_screenshot)) {
    draw();
    take_screenshots(option_screenshot);
    window_.swap();
    drawn_ui_hash_ = ui_hash;
    last_redraw_ = now;
  }
  check_exit();
}

void DisplayApp::on_frame_complete() {
  const FrameStatus& f = frames_.status();
  if (f.preview) {
    last_preview_seconds_ = f.seconds;
    return previews_.completed(now_seconds());
  }
  ++refined_frames_;
  log_ << "dtracer_server: gui: refined frame " << refined_frames_ << " ("
       << describe(frames_.params()) << ") in " << f.seconds << " s, " << f.samples_per_second()
       << " samples/s; UI frame "
       << "while rendering: longest " << timing_.max_ms() << " ms, mean " << timing_.mean_ms()
       << " ms\n";
  if (animation_.rendering() && f.generation == animation_generation_) {
    if (animation_.render_to_files) {
      try {
        save_frame(
            animation_file_name(animation_.file_pattern, uint32_t(animation_.current_frame())));
      } catch (const InputError& error) {
        animation_.stop();
        return say(error.what(), true);
      }
    }
    animation_.frame_done();
    if (!animation_.playing()) say("animation done");
  }
}

void DisplayApp::poll_clients(double now) {
  if (now - clients_polled_ < kClientPollSeconds) return;
  clients_polled_ = now;
  clients_ = server_.clients();
}

void DisplayApp::run_script(double now) {
  try {
    script_.step(*this, now);
  } catch (const std::exception& error) {
    log_ << "dtracer_server: gui-script " << error.what() << "\n";
    exit_code_ = 1;
    quit_ = true;
  }
}

void DisplayApp::apply(const UiActions& a, double now) {
  if (a.reset_camera) camera_.reset();
  if (a.save_frame) save_frame(export_path(exports_));
  if (a.screenshot) {
    std::filesystem::path path(exports_.name.empty() ? "dtracer" : exports_.name);
    pending_screenshot_ = path.replace_extension().string() + "_window.png";
  }
  if (a.add_point) add_point(edit_.new_time);
  auto& points = animation_.path.points;
  const bool selected = edit_.selected >= 0 && size_t(edit_.selected) < points.size();
  if (a.remove_point && selected) {
    points.erase(points.begin() + edit_.selected);
    edit_.selected = std::min(edit_.selected, int(points.size()) - 1);
  } else if (a.go_to_point && selected) {
    CameraPath single{{points[size_t(edit_.selected)]}};
    camera_.set(camera_at(single, 0.0, camera_.camera().up));
  }
  if (a.save_path) save_path(edit_.path_file);
  if (a.load_path) load_path(edit_.path_file);
  if (a.toggle_play) toggle_play(now);
  if (a.toggle_panel) show_panel_ = !show_panel_;
  if (a.quit) quit_ = true;
}

void DisplayApp::update_animation(double now, bool user_moved) {
  if (!animation_.playing()) return;
  if (user_moved) {
    animation_.stop();
    return say("animation stopped: the camera moved");
  }
  const glm::vec3 up = camera_.camera().up;
  if (animation_.mode == AnimationMode::kRealtime) {
    // Moving the camera is enough: schedule_frame renders previews while it
    // changes and refines at the end.
    return camera_.set(camera_at(animation_.path, animation_.real_time(now), up));
  }
  if (const std::optional<SequenceFrame> frame = animation_.next_frame()) {
    camera_.set(frame->camera);
    begin_frame(false);
  }
}

void DisplayApp::schedule_frame(double now) {
  const CameraView& camera = camera_.camera();
  if (!same_camera(camera, previous_camera_)) last_move_ = now;
  previous_camera_ = camera;
  const FrameStatus& f = frames_.status();
  if (f.generation == 0) return begin_frame(false);
  // A field being typed into or a slider being dragged applies on release:
  // every keystroke of "128" must not restart the frame.
  if (!same_settings(settings_.render, requested_settings_) && !ImGui::IsAnyItemActive()) {
    return begin_frame(false);
  }
  if (!same_camera(camera, requested_camera_)) {
    // Blocks come back top row first: restarting a preview at every UI frame
    // would only ever refresh the top of the image.
    if (!f.preview || f.complete || f.seconds > preview_max_age(last_preview_seconds_)) {
      begin_frame(settings_.preview_while_moving);
    }
    return;
  }
  if (f.preview && now - last_move_ > kSettleSeconds) return begin_frame(false);
  if (const std::optional<uint32_t> pass = refinement()) begin_frame(false, *pass);
}

void DisplayApp::begin_frame(bool preview, uint32_t pass_spp) {
  const uint32_t scale = preview ? settings_.preview_scale : 1;
  RenderParams params = preview ? preview_params(settings_.render, scale) : settings_.render;
  if (pass_spp > 0) params.spp = pass_spp;
  if (preview) {
    previews_.began(now_seconds());
  } else if (const std::optional<PreviewRate::Spell> spell = previews_.end()) {
    log_ << "dtracer_server: gui: " << spell->complete << " previews complete in " << spell->seconds
         << " s of moving (" << spell->per_second() << " frames/s, "
         << describe(preview_params(settings_.render, settings_.preview_scale)) << ")\n";
  }
  if (!preview) shown_spp_ = params.spp;
  params.camera = camera_.camera();
  frames_.begin(params, preview, scale);
  requested_camera_ = params.camera;
  requested_settings_ = settings_.render;
  // A setting changed mid-animation re-renders the animation's frame: that
  // new frame is the one to wait for.
  if (animation_.rendering()) animation_generation_ = frames_.status().generation;
}

PixelRect DisplayApp::image_clip() const {
  const Size2 fb = window_.framebuffer_size();
  const int panel = show_panel_ ? int(kPanelWidth * window_.pixel_ratio()) : 0;
  return image_area(fb.width, fb.height, panel);
}

PixelRect DisplayApp::image_rect() const {
  return letterbox(image_clip(), settings_.render.width, settings_.render.height, settings_.zoom);
}

void DisplayApp::draw() {
  const Size2 fb = window_.framebuffer_size();
  glViewport(0, 0, fb.width, fb.height);
  glClearColor(0.12f, 0.12f, 0.13f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  image_rect_ = image_rect();
  view_.draw(image_rect_, image_clip(), fb.height, settings_.render.range);
  window_.draw_imgui();
}

bool DisplayApp::screenshot_due() const {
  return !options_.screenshot.empty() && !option_screenshot_done_ && script_.finished() &&
         settled();
}

bool DisplayApp::needs_redraw(double now, uint64_t ui_hash, bool screenshot) const {
  if (screenshot || pending_screenshot_ || ui_hash != drawn_ui_hash_) return true;
  if (view_.changed(settings_.render.range) || now - last_redraw_ > kRedrawSeconds) return true;
  return image_rect() != image_rect_;  // zoom, panel shown or hidden, window resized
}

void DisplayApp::take_screenshots(bool option_due) {
  if (!pending_screenshot_ && !option_due) return;
  const Size2 fb = window_.framebuffer_size();
  std::vector<std::filesystem::path> paths;
  if (pending_screenshot_) paths.push_back(*pending_screenshot_);
  if (option_due) paths.push_back(options_.screenshot);
  pending_screenshot_.reset();
  option_screenshot_done_ |= option_due;
  // Read back now (the pixels are this frame's); encode on the writer thread.
  const auto pixels =
      std::make_shared<const std::vector<uint8_t>>(read_window_pixels(fb.width, fb.height));
  for (const auto& path : paths) {
    std::ostringstream done;
    done << "screenshot " << path.string() << " (" << fb.width << "x" << fb.height << ", image at "
         << image_rect_.x << " " << image_rect_.y << " " << image_rect_.width << "x"
         << image_rect_.height << ")";
    writer_.post([path, pixels, fb] { write_png(path, fb.width, fb.height, *pixels); }, done.str());
  }
}

void DisplayApp::check_exit() {
  if (options_.exit_after_frames == 0 || refined_frames_ < options_.exit_after_frames) return;
  if (!script_.finished() || pending_screenshot_) return;
  if (!options_.screenshot.empty() && !option_screenshot_done_) return;
  quit_ = true;
}

bool DisplayApp::frame_settled() const {
  const FrameStatus& f = frames_.status();
  return f.generation != 0 && f.complete && !f.preview &&
         same_camera(camera_.camera(), requested_camera_) &&
         same_settings(settings_.render, requested_settings_) && !animation_.playing();
}

// Passes refine a still camera's frame; an animation's frames are its own.
std::optional<uint32_t> DisplayApp::refinement() const {
  if (!frame_settled() || animation_.rendering()) return std::nullopt;
  return next_refinement(settings_.render, shown_spp_, settings_.refine_spp,
                         frames_.status().estimated_rmse());
}

// Settled: the frame asked for is complete and no pass is to follow it.
bool DisplayApp::settled() const {
  return frame_settled() && !refinement();
}

void DisplayApp::run(const ScriptCommand& c) {
  if (run_camera_command(c) || run_animation_command(c)) return;
  const std::string& n = c.name;
  if (n == "set") return apply_setting(settings_, c.args[0], c.args[1]);
  if (n == "export") return save_frame(c.args[0]);
  if (n == "screenshot") {
    pending_screenshot_ = c.args[0];
  } else if (n == "quit") {
    quit_ = true;
  } else {
    throw InputError("not supported");  // load_gui_script lets no other name through
  }
}

bool DisplayApp::run_camera_command(const ScriptCommand& c) {
  const std::string& n = c.name;
  if (n == "orbit") {
    camera_.orbit(number(c, 0), number(c, 1));
  } else if (n == "look") {
    camera_.look(number(c, 0), number(c, 1));
  } else if (n == "move") {
    camera_.move({number(c, 0), number(c, 1), number(c, 2)});
  } else if (n == "pan") {
    camera_.pan(number(c, 0), number(c, 1));
  } else if (n == "dolly") {
    camera_.dolly(number(c, 0));
  } else if (n == "fov") {
    camera_.set_fov(number(c, 0));
  } else if (n == "reset") {
    camera_.reset();
  } else {
    return false;
  }
  return true;
}

bool DisplayApp::run_animation_command(const ScriptCommand& c) {
  const std::string& n = c.name;
  if (n == "point") {
    add_point(std::stod(c.args[0]));
  } else if (n == "save_path") {
    save_path(c.args[0]);
  } else if (n == "load_path") {
    load_path(c.args[0]);
  } else if (n == "mode") {
    animation_.mode = c.args[0] == "frames"     ? AnimationMode::kFrames
                      : c.args[0] == "realtime" ? AnimationMode::kRealtime
                                                : AnimationMode::kAnimation;
  } else if (n == "fps") {
    animation_.fps = std::max(0.01, std::stod(c.args[0]));
  } else if (n == "render_to") {
    animation_.render_to_files = c.args[0] != "off";
    if (animation_.render_to_files) animation_.file_pattern = c.args[0];
  } else if (n == "play") {
    if (!animation_.play(now_seconds(), camera_.camera().up)) {
      throw InputError("the camera path is empty");
    }
  } else if (n == "stop") {
    animation_.stop();
  } else {
    return false;
  }
  return true;
}

// The sequence options of the command line (--path, --mode, --fps, -o) set
// up the animation panel and the export fields, ready to play or save.
void DisplayApp::take_sequence_options(const ServerCommand& command) {
  animation_.mode = command.mode;
  animation_.fps = command.fps;
  if (command.camera_path) {
    animation_.path = load_camera_path(*command.camera_path);
    edit_.path_file = command.camera_path->string();
    if (!animation_.path.points.empty()) edit_.new_time = animation_.path.end() + 1.0;
  }
  for (const std::filesystem::path& output : command.outputs) {
    if (output.string().find('%') != std::string::npos) {
      animation_.file_pattern = output.string();
      animation_.render_to_files = true;
    } else {
      exports_.name = output.string();
      exports_.format = image_format_for(output);
    }
  }
}

void DisplayApp::save_frame(const std::filesystem::path& path) {
  // A copy (a few MB, a millisecond): the display keeps changing the original.
  auto frame = std::make_shared<const FrameImage>(frames_.shown());
  const float range = settings_.render.range;
  writer_.post([path, frame, range] { export_frame(path, *frame, range); },
               "saved " + path.string() + (frames_.status().complete ? "" : " (frame incomplete)"));
}

void DisplayApp::add_point(double time) {
  const CameraView& c = camera_.camera();
  insert_control_point(animation_.path, {time, c.position, c.target, c.vertical_fov_degrees});
  char text[64];
  std::snprintf(text, sizeof text, "control point at t = %.2f s", time);
  say(text);
  edit_.new_time = time + 1.0;
}

void DisplayApp::save_path(const std::filesystem::path& path) {
  try {
    save_camera_path(path, animation_.path);
    say("saved " + std::to_string(animation_.path.points.size()) + " control point(s) to " +
        path.string());
  } catch (const std::exception& error) {
    say(error.what(), true);
  }
}

void DisplayApp::load_path(const std::filesystem::path& path) {
  try {
    animation_.stop();
    animation_.path = load_camera_path(path);
    edit_.selected = -1;
    edit_.new_time = animation_.path.points.empty() ? 0.0 : animation_.path.end() + 1.0;
    say("loaded " + std::to_string(animation_.path.points.size()) + " control point(s)");
  } catch (const std::exception& error) {
    say(error.what(), true);
  }
}

void DisplayApp::toggle_play(double now) {
  if (animation_.playing()) {
    animation_.stop();
    return say("animation stopped");
  }
  if (!animation_.play(now, camera_.camera().up)) return say("add control points first (P)", true);
  say("playing " + std::to_string(animation_.frame_count()) + " frame(s)");
}

void DisplayApp::report_writes() {
  for (const WriteResult& result : writer_.take_results()) {
    log_ << "dtracer_server: gui: " << result.message << "\n";
    message_ = result.message;
    message_is_error_ = result.error;
  }
}

void DisplayApp::say(const std::string& text, bool error) {
  message_ = text;
  message_is_error_ = error;
  if (error) log_ << "dtracer_server: gui: " << text << "\n";
}

}  // namespace dtracer
