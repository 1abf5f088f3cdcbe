// The desktop display: its pure parts (layout, camera moves, settings,
// scripts, animation, block hand-off) directly, and the whole window end to
// end under Xvfb: a scripted camera move, a changed setting and an export,
// then the window's pixels against the headless render of the same camera.
//
// The end-to-end test runs the server binary when its CLI has the display
// flags (--gui-script ...); until then it runs this test binary as the server
// (child mode below), which calls the same serve_interactive() that
// server/main.cpp calls.
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "core/image/image_io.h"
#include "core/loader/scene_loader.h"
#include "core/protocol/protocol.h"
#include "core/scene/camera_path.h"
#include "core/util/error.h"
#include "server/app/server_cli.h"
#include "server/display/animation.h"
#include "server/display/block_queue.h"
#include "server/display/camera.h"
#include "server/display/export.h"
#include "server/display/frames.h"
#include "server/display/interactive.h"
#include "server/display/layout.h"
#include "server/display/script.h"
#include "server/display/settings.h"
#include "server/display/timing.h"
#include "tests/support/command.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

// A scratch directory per test, removed at exit unless some test failed
// (then its files, the server log among them, stay for a look).
fs::path temp_dir(const std::string& name) {
  struct Cleanup {
    std::vector<fs::path> dirs;
    ~Cleanup() {
      if (::testing::UnitTest::GetInstance()->failed_test_count() > 0) return;
      for (const fs::path& dir : dirs) fs::remove_all(dir);
    }
  };
  static Cleanup cleanup;
  const fs::path dir =
      fs::temp_directory_path() / ("dtracer_gui_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  cleanup.dirs.push_back(dir);
  return dir;
}

fs::path write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

// ---------------------------------------------------------------- layout

TEST(GuiLayout, FitLetterboxesKeepingAspect) {
  const PixelRect area{0, 0, 860, 800};
  EXPECT_EQ(letterbox(area, 640, 480, Zoom::kFit), (PixelRect{0, 77, 860, 645}));
  EXPECT_EQ(letterbox(area, 100, 400, Zoom::kFit), (PixelRect{330, 0, 200, 800}));
}

TEST(GuiLayout, ActualSizeIsCentredOnWholePixels) {
  const PixelRect area{0, 0, 861, 800};
  EXPECT_EQ(letterbox(area, 320, 240, Zoom::kActual), (PixelRect{270, 280, 320, 240}));
  // Larger than the area: centred and clipped by the caller.
  EXPECT_EQ(letterbox({0, 0, 100, 100}, 300, 200, Zoom::kActual), (PixelRect{-100, -50, 300, 200}));
}

TEST(GuiLayout, PanelTakesTheRightEdge) {
  EXPECT_EQ(image_area(1280, 800, 420), (PixelRect{0, 0, 860, 800}));
  EXPECT_EQ(image_area(300, 800, 420), (PixelRect{0, 0, 0, 800}));
  EXPECT_EQ(image_area(1280, 800, 0), (PixelRect{0, 0, 1280, 800}));
}

// ---------------------------------------------------------------- camera

CameraView test_camera() {
  CameraView c;
  c.position = {0, -6.5f, 2.2f};
  c.target = {0, 0, 0.7f};
  c.up = {0, 0, 1};
  c.vertical_fov_degrees = 40;
  return c;
}

TEST(GuiCamera, OrbitKeepsTheDistanceToTheTarget) {
  CameraController camera(test_camera(), 10.0f);
  const float before = glm::length(camera.camera().position - camera.camera().target);
  camera.orbit(30, 10);
  EXPECT_NEAR(glm::length(camera.camera().position - camera.camera().target), before, 1e-4f);
  EXPECT_EQ(camera.camera().target, test_camera().target);
  EXPECT_GT(camera.camera().position.z, test_camera().position.z);  // positive pitch: eye rises
  EXPECT_GT(camera.camera().position.x, 0.0f);                      // positive yaw: eye goes right
}

TEST(GuiCamera, LookKeepsTheEyeAndMoveKeepsTheView) {
  CameraController camera(test_camera(), 10.0f);
  camera.look(20, -5);
  EXPECT_EQ(camera.camera().position, test_camera().position);
  EXPECT_LT(camera.camera().target.x, 0.0f);  // positive yaw turns left
  const glm::vec3 view = camera.camera().target - camera.camera().position;
  camera.move({0.1f, 0.0f, 0.2f});
  EXPECT_NEAR(glm::length(camera.camera().target - camera.camera().position - view), 0, 1e-4f);
}

TEST(GuiCamera, MovesScaleWithTheScene) {
  CameraController small(test_camera(), 1.0f), large(test_camera(), 100.0f);
  small.move({0, 0, 0.01f});
  large.move({0, 0, 0.01f});
  const float small_step = glm::length(small.camera().position - test_camera().position);
  const float large_step = glm::length(large.camera().position - test_camera().position);
  EXPECT_NEAR(large_step / small_step, 100.0f, 1e-2f);
}

TEST(GuiCamera, PitchStopsShortOfTheUpAxis) {
  CameraController camera(test_camera(), 10.0f);
  camera.orbit(0, 500);
  const glm::vec3 offset = glm::normalize(camera.camera().position - camera.camera().target);
  EXPECT_LT(offset.z, std::cos(glm::radians(0.9f)));
  EXPECT_GT(offset.z, 0.99f);
  camera.look(0, -500);
  const glm::vec3 view = glm::normalize(camera.camera().target - camera.camera().position);
  EXPECT_GT(view.z, -std::cos(glm::radians(0.9f)));
}

TEST(GuiCamera, DollyAndReset) {
  CameraController camera(test_camera(), 10.0f);
  const float before = glm::length(camera.camera().position - camera.camera().target);
  camera.dolly(0.5f);
  EXPECT_NEAR(glm::length(camera.camera().position - camera.camera().target), before * 0.5f, 1e-4f);
  camera.dolly(0.0f);  // never onto the target
  EXPECT_GT(glm::length(camera.camera().position - camera.camera().target), 0.0f);
  camera.reset();
  EXPECT_EQ(camera.camera().position, test_camera().position);
}

TEST(GuiCamera, SceneSizeIsTheBoundingBoxDiagonal) {
  Scene scene;
  scene.vertices = {{0, 0, 0}, {3, 0, 0}, {3, 4, 0}};
  EXPECT_FLOAT_EQ(scene_size(scene), 5.0f);
  EXPECT_FLOAT_EQ(scene_size(Scene{}), 1.0f);
}

// ---------------------------------------------------------------- settings

TEST(GuiSettings, ApplySettingParsesAndChecks) {
  DisplaySettings s;
  apply_setting(s, "algorithm", "pt");
  apply_setting(s, "spp", "16");
  apply_setting(s, "block", "16x8");
  apply_setting(s, "range", "2.5");
  apply_setting(s, "zoom", "1");
  apply_setting(s, "target_error", "0.01");
  EXPECT_EQ(s.render.algorithm, Algorithm::kPathTracing);
  EXPECT_EQ(s.render.target_error, 0.01);
  EXPECT_EQ(s.render.spp, 16u);
  EXPECT_EQ(s.render.block_width, 16u);
  EXPECT_EQ(s.render.block_height, 8u);
  EXPECT_EQ(s.render.range, 2.5f);
  EXPECT_EQ(s.zoom, Zoom::kActual);
  EXPECT_THROW(apply_setting(s, "colour", "1"), InputError);
  EXPECT_THROW(apply_setting(s, "spp", "many"), InputError);
  EXPECT_THROW(apply_setting(s, "algorithm", "raster"), InputError);
  EXPECT_THROW(apply_setting(s, "target_error", "small"), InputError);
  for (const char* bad : {"0x8", "16x0", "16", "16x", "x8", "-1x8", "16x8x2"}) {
    EXPECT_THROW(apply_setting(s, "block", bad), InputError) << bad;
  }
  EXPECT_EQ(s.render.block_width, 16u);  // a refused value leaves the block as it was
  EXPECT_EQ(s.render.block_height, 8u);
  apply_setting(s, "target_error", "-1");  // held to the range RENDER accepts
  EXPECT_EQ(s.render.target_error, 0.0);
  apply_setting(s, "depth", "1000");
  apply_setting(s, "bounces", "100000");
  EXPECT_EQ(s.render.depth, kMaxDepth);
  EXPECT_EQ(s.render.bounces, kMaxBounces);
  s.render.width = s.render.height = 8192;
  apply_setting(s, "block", "8192x8192");
  EXPECT_EQ(s.render.block_width, 8192u);
  EXPECT_EQ(uint64_t{s.render.block_width} * s.render.block_height, kMaxBlockPixels);
}

TEST(GuiSettings, PreviewIsCheapAndKeepsTheRest) {
  RenderParams user;
  user.spp = 64;
  user.depth = 8;
  user.bounces = 6;
  user.time_limit = 5;
  user.seed = 7;
  user.width = 641;
  user.height = 480;
  user.block_width = 32;
  user.block_height = 500;
  RenderParams preview = preview_params(user, 1);
  EXPECT_EQ(preview.width, 641u);
  EXPECT_EQ(preview.height, 480u);
  preview = preview_params(user, 2);
  EXPECT_EQ(preview.width, 321u);  // rounded up: its pixels cover the whole image
  EXPECT_EQ(preview.height, 240u);
  EXPECT_EQ(preview.block_width, 32u);
  EXPECT_EQ(preview.block_height, 240u);  // no block larger than the frame
  EXPECT_EQ(preview.spp, 1u);
  EXPECT_EQ(preview.depth, 2u);
  EXPECT_EQ(preview.bounces, 2u);
  EXPECT_EQ(preview.time_limit, 0.0);
  EXPECT_EQ(preview.seed, 7u);
  EXPECT_FALSE(same_settings(preview, user));
  RenderParams moved = user;
  moved.camera.position.x += 1;
  EXPECT_TRUE(same_settings(moved, user));  // the camera is not a setting
}

TEST(GuiSettings, ASlowFarmsPreviewsRunToTheEnd) {
  EXPECT_DOUBLE_EQ(preview_max_age(0.0), 0.25) << "before any preview completed";
  EXPECT_DOUBLE_EQ(preview_max_age(0.05), 0.25);
  EXPECT_DOUBLE_EQ(preview_max_age(0.6), 1.2) << "twice the last preview's time";
}

TEST(GuiSettings, RefinementDoublesUpToItsTargetAndNotPast) {
  RenderParams user;
  user.spp = 3;
  const double nan = std::nan("");
  EXPECT_EQ(next_refinement(user, 3, 0, nan), std::nullopt) << "off";
  EXPECT_EQ(next_refinement(user, 3, 20, nan), 6u);
  EXPECT_EQ(next_refinement(user, 12, 20, nan), 20u) << "the last pass is the target";
  EXPECT_EQ(next_refinement(user, 20, 20, nan), std::nullopt);
  EXPECT_EQ(next_refinement(user, 3, 2, nan), std::nullopt) << "already past it";
  user.target_error = 0.01;
  EXPECT_EQ(next_refinement(user, 3, 20, 0.02), 6u);
  EXPECT_EQ(next_refinement(user, 3, 20, nan), 6u) << "no estimate yet";
  EXPECT_EQ(next_refinement(user, 3, 20, 0.01), std::nullopt) << "the target is met";
  user.target_error = 0.0;
  user.time_limit = 2.0;
  EXPECT_EQ(next_refinement(user, 3, 20, nan), std::nullopt) << "a time limit spends its time";
}

TEST(GuiSettings, OnlyTheStopRangeOfAnAdaptiveFrameNeedsANewFrame) {
  RenderParams a, b;
  b.range = 4.0f;
  EXPECT_TRUE(same_settings(a, b));  // the shader alone applies it
  a.pilot = b.pilot = PilotMethod::kSnr;
  EXPECT_TRUE(same_settings(a, b));  // the stop has a range of its own
  b.stop_range = 256.0f;
  EXPECT_FALSE(same_settings(a, b));
  a.pilot = b.pilot = PilotMethod::kOff;
  EXPECT_TRUE(same_settings(a, b));  // fixed sampling has no stop
  DisplaySettings s;
  apply_setting(s, "stop_range", "4096");
  EXPECT_EQ(s.render.stop_range, 4096.0f);
  EXPECT_THROW(apply_setting(s, "stop_range", "nan"), InputError);
  apply_setting(s, "stop_range", "-5");  // clamped, as the panel's field is
  EXPECT_GT(s.render.stop_range, 0.0f);
  apply_setting(s, "pilot", "halfbuffer");
  EXPECT_EQ(s.render.pilot, PilotMethod::kHalfBuffer);
  EXPECT_THROW(apply_setting(s, "pilot", "magic"), InputError);
  s.render.pilot = PilotMethod::kContrast;
  EXPECT_EQ(preview_params(s.render, 2).pilot, PilotMethod::kOff);
  apply_setting(s, "preview_scale", "3");
  EXPECT_EQ(s.preview_scale, 3u);
  apply_setting(s, "preview_scale", "0");  // clamped to 1..4, as the panel's slider
  EXPECT_EQ(s.preview_scale, 1u);
  apply_setting(s, "preview_scale", "9");
  EXPECT_EQ(s.preview_scale, 4u);
  EXPECT_THROW(apply_setting(s, "preview_scale", "half"), InputError);
}

// ---------------------------------------------------------------- scripts

std::string script_error(const std::string& text) {
  const fs::path path = write_file(temp_dir("script") / "s.txt", text);
  try {
    load_gui_script(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(GuiScript, ErrorsNameFileLineAndProblem) {
  EXPECT_NE(script_error("wait\nfly 1 2\n").find("s.txt:2: unknown command 'fly'"),
            std::string::npos);
  EXPECT_NE(script_error("# c\norbit 10\n").find(":2: orbit takes 2 argument(s), not 1"),
            std::string::npos);
  EXPECT_NE(script_error("dolly near\n").find(":1: dolly: 'near' is not a number"),
            std::string::npos);
  EXPECT_NE(script_error("set spp lots\n").find(":1: set spp: 'lots' is not a number"),
            std::string::npos);
  EXPECT_NE(script_error("mode loop\n").find(":1: mode: 'loop' is not frames"), std::string::npos);
  EXPECT_EQ(script_error("wait\nwait 5\norbit 1 2 # comment\n\nquit\n"), "");
}

class FakeHost : public ScriptHost {
 public:
  bool settled() const override { return settled_; }
  void run(const ScriptCommand& command) override { ran.push_back(command.name); }
  bool settled_ = false;
  std::vector<std::string> ran;
};

TEST(GuiScript, WaitsForTheFrameAndTheClock) {
  const fs::path path =
      write_file(temp_dir("runner") / "s.txt", "orbit 1 2\nwait 10\nset spp 2\nsleep 1\nquit\n");
  ScriptRunner runner(load_gui_script(path));
  FakeHost host;
  EXPECT_FALSE(runner.waiting_for_frame());
  runner.step(host, 0.0);
  EXPECT_EQ(host.ran, std::vector<std::string>{"orbit"});
  runner.step(host, 1.0);  // not settled yet
  EXPECT_EQ(host.ran.size(), 1u);
  // The display redraws at its rendering rate, not its moving one, meanwhile.
  EXPECT_TRUE(runner.waiting_for_frame());
  host.settled_ = true;
  runner.step(host, 2.0);  // wait done; set; sleep starts at 2.0
  EXPECT_EQ(host.ran, (std::vector<std::string>{"orbit", "set"}));
  runner.step(host, 2.5);
  EXPECT_EQ(host.ran.size(), 2u);
  EXPECT_FALSE(runner.waiting_for_frame()) << "a sleep is the script's own timing";
  runner.step(host, 3.0);
  EXPECT_EQ(host.ran.back(), "quit");
  EXPECT_TRUE(runner.finished());
}

TEST(GuiScript, WaitTimesOut) {
  const fs::path path = write_file(temp_dir("timeout") / "s.txt", "wait 5\n");
  ScriptRunner runner(load_gui_script(path));
  FakeHost host;
  runner.step(host, 0.0);
  EXPECT_THROW(runner.step(host, 6.0), InputError);
}

// ---------------------------------------------------------------- animation

TEST(GuiAnimation, FrameFileNames) {
  EXPECT_EQ(animation_file_name("frames/f_%04d.png", 7), fs::path("frames/f_0007.png"));
  EXPECT_EQ(animation_file_name("f%d.exr", 12), fs::path("f12.exr"));
  EXPECT_EQ(animation_file_name("out/shot.png", 3), fs::path("out/shot_0003.png"));
  EXPECT_THROW(animation_file_name("a%sb%d.png", 1), InputError);
}

TEST(GuiAnimation, FrameCountsPerMode) {
  AnimationPlayer player;
  player.path.points = {{0.0, {0, 0, 0}, {0, 1, 0}, 45}, {2.0, {1, 0, 0}, {1, 1, 0}, 45}};
  player.mode = AnimationMode::kFrames;
  EXPECT_EQ(player.frame_count(), 2u);
  player.mode = AnimationMode::kAnimation;
  player.fps = 24;
  EXPECT_EQ(player.frame_count(), 49u);  // 0, 1/24, ..., 2
  player.mode = AnimationMode::kRealtime;
  EXPECT_EQ(player.frame_count(), 0u);
}

TEST(GuiAnimation, PlaysFrameByFrame) {
  AnimationPlayer player;
  EXPECT_FALSE(player.play(0.0, {0, 0, 1}));  // nothing to play
  player.path.points = {{0.0, {0, 0, 0}, {0, 1, 0}, 45}, {1.0, {1, 0, 0}, {1, 1, 0}, 45}};
  ASSERT_TRUE(player.play(0.0, {0, 0, 1}));
  const std::optional<SequenceFrame> first = player.next_frame();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->index, 0u);
  EXPECT_EQ(first->camera.position, player.path.points[0].position);
  EXPECT_FALSE(player.next_frame());  // still rendering frame 0
  player.frame_done();
  EXPECT_EQ(player.next_frame()->index, 1u);
  player.frame_done();
  EXPECT_FALSE(player.playing());
}

TEST(GuiAnimation, RealTimeFollowsTheClockAndStops) {
  AnimationPlayer player;
  player.mode = AnimationMode::kRealtime;
  player.path.points = {{1.0, {0, 0, 0}, {0, 1, 0}, 45}, {3.0, {1, 0, 0}, {1, 1, 0}, 45}};
  ASSERT_TRUE(player.play(100.0, {0, 0, 1}));
  EXPECT_DOUBLE_EQ(player.real_time(100.5), 1.5);
  EXPECT_EQ(player.next_frame(), std::nullopt);
  EXPECT_DOUBLE_EQ(player.real_time(110.0), 3.0);
  EXPECT_FALSE(player.playing());
}

// The log's preview frame rate: previews completed over one spell of moving.
TEST(GuiTiming, PreviewRateCountsOneSpellOfMoving) {
  PreviewRate rate;
  EXPECT_FALSE(rate.end().has_value()) << "nothing moved";
  rate.completed(0.5);  // a refined frame's completion is no preview's
  rate.began(1.0);
  rate.began(1.1);  // the next preview of the same spell
  rate.completed(1.2);
  rate.completed(1.5);
  const std::optional<PreviewRate::Spell> spell = rate.end();
  ASSERT_TRUE(spell.has_value());
  EXPECT_EQ(spell->complete, 2u);
  EXPECT_DOUBLE_EQ(spell->seconds, 0.5);
  EXPECT_DOUBLE_EQ(spell->per_second(), 4.0);
  EXPECT_FALSE(rate.end().has_value()) << "the spell ended";
  rate.began(3.0);
  EXPECT_FALSE(rate.end().has_value()) << "no preview of this spell completed";
}

// ---------------------------------------------------------------- block hand-off

TEST(GuiBlocks, CopiesOneBlockAndWakesOncePerBatch) {
  FrameImage frame(5, 4);
  BlockRadiance all;
  for (int i = 0; i < 20; ++i) {
    all.rgb.insert(all.rgb.end(), {float(i), float(i) + 0.25f, float(i) + 0.5f});
    all.samples.push_back(uint32_t(i));
  }
  frame.set_block(Block{0, 0, 0, 5, 4}, all);
  const Block block{3, 3, 2, 2, 2};  // pixels (3,2) (4,2) (3,3) (4,3)
  const BlockCopy copy = copy_block(9, block, frame);
  EXPECT_EQ(copy.generation, 9u);
  EXPECT_EQ(copy.pixels.samples, (std::vector<uint32_t>{13, 14, 18, 19}));
  EXPECT_EQ(copy.pixels.rgb[3], 14.0f);

  int wakes = 0;
  BlockQueue queue([&] { ++wakes; });
  queue.push(copy);
  queue.push(copy);
  EXPECT_EQ(wakes, 1);
  EXPECT_EQ(queue.take().size(), 2u);
  queue.push(copy);
  EXPECT_EQ(wakes, 2);
  queue.close();
  queue.push(copy);
  EXPECT_TRUE(queue.take().empty());
  EXPECT_EQ(wakes, 2);
}

// A coarse preview's block lands in the full-size image as scale x scale
// copies of each pixel, clipped at the image's edge.
TEST(GuiBlocks, APreviewBlockIsShownEnlarged) {
  BlockCopy small{4, Block{1, 2, 1, 2, 2}, {}};  // preview pixels (2,1) (3,1) (2,2) (3,2)
  for (int i = 0; i < 4; ++i) {
    small.pixels.rgb.insert(small.pixels.rgb.end(), {float(i), 0.5f, 1.0f});
    small.pixels.samples.push_back(1);
    small.pixels.variance.push_back(float(i) / 8);
  }
  // Scale 2 into a 7 x 5 image: the block covers x 4..7 and y 2..5, clipped to 4..6, 2..4.
  const BlockCopy big = enlarged(small, 2, 7, 5);
  EXPECT_EQ(big.generation, 4u);
  EXPECT_EQ(big.block.x, 4u);
  EXPECT_EQ(big.block.y, 2u);
  EXPECT_EQ(big.block.width, 3u);
  EXPECT_EQ(big.block.height, 3u);
  ASSERT_EQ(big.pixels.rgb.size(), 27u);
  const std::vector<float> reds = {0, 0, 1, 0, 0, 1, 2, 2, 3};  // row by row
  for (size_t i = 0; i < 9; ++i) EXPECT_EQ(big.pixels.rgb[3 * i], reds[i]) << i;
  EXPECT_EQ(big.pixels.variance[8], 3.0f / 8);
  EXPECT_EQ(big.pixels.samples, std::vector<uint32_t>(9, 1));
  const BlockCopy same = enlarged(small, 1, 7, 5);
  EXPECT_EQ(same.block.x, 2u);
  EXPECT_EQ(same.pixels.rgb, small.pixels.rgb);
}

TEST(GuiExport, PathFollowsTheFormat) {
  EXPECT_EQ(export_path({"out/shot.png", ImageFormat::kExr}), fs::path("out/shot.exr"));
  EXPECT_EQ(export_path({"shot", ImageFormat::kBmp}), fs::path("shot.bmp"));
  EXPECT_EQ(export_path({"", ImageFormat::kPng}), fs::path("dtracer.png"));
}

// ---------------------------------------------------------------- end to end

// Child mode: DTRACER_GUI_CHILD holds a server command line (tab-separated);
// this process then is that server. The display flags the CLI does not have
// yet are read here, the rest by parse_server_command.
InteractiveOptions take_display_flags(std::vector<std::string>& args) {
  InteractiveOptions options;
  std::vector<std::string> rest;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--gui-script" && has_value) {
      options.gui_script = args[++i];
    } else if (a == "--screenshot" && has_value) {
      options.screenshot = args[++i];
    } else if (a == "--exit-after-frames" && has_value) {
      options.exit_after_frames = uint32_t(std::stoul(args[++i]));
    } else if (a == "--window" && has_value) {
      const std::string size = args[++i];
      options.window_width = std::stoi(size.substr(0, size.find('x')));
      options.window_height = std::stoi(size.substr(size.find('x') + 1));
    } else {
      rest.push_back(a);
    }
  }
  args = rest;
  return options;
}

int serve_as_child(const std::string& command_line) {
  std::vector<std::string> args = {"dtracer_server"};
  std::istringstream in(command_line);
  for (std::string word; std::getline(in, word, '\t');) args.push_back(word);
  const InteractiveOptions options = take_display_flags(args);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  int exit_code = 0;
  const auto command = parse_server_command(int(argv.size()), argv.data(), exit_code);
  if (!command) return exit_code;
  try {
    LoadReport report;
    const fs::path* config = command->config ? &*command->config : nullptr;
    const Scene scene = load_scene(command->scene, config, report);
    return serve_interactive(*command, scene, options);
  } catch (const std::exception& error) {
    std::cerr << "dtracer_server: " << error.what() << "\n";
    return 1;
  }
}

// gtest sets environments up only when some test is selected: the child is
// started with a filter that selects one cheap test.
class ChildMode : public ::testing::Environment {
 public:
  void SetUp() override {
    if (const char* command_line = std::getenv("DTRACER_GUI_CHILD")) {
      std::exit(serve_as_child(command_line));
    }
  }
};
[[maybe_unused]] ::testing::Environment* const child_mode =
    ::testing::AddGlobalTestEnvironment(new ChildMode);

std::string shell_quoted(const std::string& word) {
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

bool on_path(const std::string& program) {
  return std::system(("command -v " + program + " >/dev/null 2>&1").c_str()) == 0;
}

bool server_has_display_flags() {
  const std::string command = std::string(shell_quoted(DTRACER_SERVER_EXE)) + " --help 2>&1";
  return test::run_command(command).output.find("--gui-script") != std::string::npos;
}

// Runs the display server with `args`, under Xvfb when there is one; its
// stderr goes to `log`. Returns its exit status.
int run_display_server(const std::vector<std::string>& args, const fs::path& log) {
  std::string command = "timeout 90 ";
  if (on_path("xvfb-run")) command += "xvfb-run -a -s '-screen 0 1280x800x24' ";
  if (server_has_display_flags()) {
    command += shell_quoted(DTRACER_SERVER_EXE);
    for (const std::string& a : args) command += " " + shell_quoted(a);
  } else {
    std::string joined;
    for (const std::string& a : args) joined += (joined.empty() ? "" : "\t") + a;
    command = "DTRACER_GUI_CHILD=" + shell_quoted(joined) + " " + command + "/proc/" +
              std::to_string(::getpid()) + "/exe --gtest_filter=GuiLayout.PanelTakesTheRightEdge";
  }
  // Scene paths are relative to the source tree, as ctest runs the tests.
  command = "cd " + shell_quoted(DTRACER_SOURCE_DIR) + " && " + command + " >/dev/null 2>" +
            shell_quoted(log.string());
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<uint8_t> read_rgb8(const fs::path& path, int& width, int& height) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) return {};
  width = in->spec().width;
  height = in->spec().height;
  std::vector<uint8_t> pixels(size_t(width) * height * 3);
  in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, pixels.data());
  return pixels;
}

// The scene of the window tests, and the script's moves and settings that
// scripted_camera and render_headless repeat.
const std::vector<std::string> kWindowScene = {"scenes/whitted/whitted.3ds",
                                               "scenes/whitted/whitted.cfg",
                                               "320",
                                               "240",
                                               "--local-clients",
                                               "2"};
constexpr const char* kScriptedMoves =
    "orbit 25 -8\n"
    "dolly 0.85\n"
    "set depth 3\n"
    "set range 1.5\n";

// The camera after the script's moves, by the same controller code from the
// same start: bit for bit the window's.
CameraView scripted_camera(uint32_t width, uint32_t height) {
  LoadReport report;
  const fs::path dir = fs::path(DTRACER_SOURCE_DIR) / "scenes/whitted";
  const fs::path config = dir / "whitted.cfg";
  const Scene scene = load_scene(dir / "whitted.3ds", &config, report);
  CameraController camera(initial_camera(scene, width, height), scene_size(scene));
  camera.orbit(25, -8);  // as the script in the test
  camera.dolly(0.85f);
  return camera.camera();
}

// The headless farm renders that camera (a one-point path: the file format
// round-trips floats exactly) with the settings the script left.
int render_headless(const std::vector<std::string>& server_args, const CameraView& camera,
                    const fs::path& dir, const fs::path& image) {
  CameraPath path;
  path.points = {{0.0, camera.position, camera.target, camera.vertical_fov_degrees}};
  save_camera_path(dir / "camera.path", path);
  std::ostringstream command;
  command << "cd " << shell_quoted(DTRACER_SOURCE_DIR) << " && timeout 60 "
          << shell_quoted(DTRACER_SERVER_EXE);
  for (const std::string& a : server_args) command << " " << shell_quoted(a);
  command << " --headless --depth 3 --range 1.5 --path "
          << shell_quoted((dir / "camera.path").string()) << " -o " << shell_quoted(image.string())
          << " >/dev/null 2>" << shell_quoted((dir / "headless.txt").string());
  const int status = std::system(command.str().c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The headless render of the scripted camera with `server_args`, as 8-bit
// RGB (with a failure, and of the wrong size, if it did not render).
std::vector<uint8_t> headless_rgb8(const std::vector<std::string>& server_args,
                                   const fs::path& dir) {
  const fs::path reference = dir / "headless.png";
  EXPECT_EQ(render_headless(server_args, scripted_camera(320, 240), dir, reference), 0)
      << read_text(dir / "headless.txt");
  int width = 0, height = 0;
  return read_rgb8(reference, width, height);
}

TEST(GuiWindow, ShowsTheHeadlessRenderOfTheScriptedCamera) {
  if (!std::getenv("DISPLAY") && !on_path("xvfb-run")) GTEST_SKIP() << "no DISPLAY, no xvfb-run";
  const fs::path dir = temp_dir("window");
  const fs::path window = dir / "window.png", exported = dir / "export.png", log = dir / "log.txt";
  const fs::path script = write_file(dir / "script.txt", "wait 60\n" + std::string(kScriptedMoves) +
                                                             "set zoom 1\n"
                                                             "wait 60\n"
                                                             "export " +
                                                             exported.string() + "\n");
  const std::vector<std::string> server_args = kWindowScene;
  std::vector<std::string> args = server_args;
  args.insert(args.end(), {"--gui-script", script.string(), "--screenshot", window.string(),
                           "--exit-after-frames", "2", "--window", "1280x800"});
  const int status = run_display_server(args, log);
  const std::string text = read_text(log);
  if (status == 3) GTEST_SKIP() << "no OpenGL 3.3 display:\n" << text;
  ASSERT_EQ(status, 0) << text;
  ASSERT_TRUE(fs::exists(exported)) << text;
  ASSERT_TRUE(fs::exists(window)) << text;

  const std::vector<uint8_t> expected = headless_rgb8(server_args, dir);
  ASSERT_EQ(expected.size(), size_t{320} * 240 * 3);
  int width = 0, height = 0;

  EXPECT_EQ(read_rgb8(exported, width, height), expected) << "the export is the frame, exactly";

  std::smatch rect;
  const std::regex screenshot_line(
      "screenshot .*window\\.png \\((\\d+)x(\\d+), image at (-?\\d+) "
      "(-?\\d+) (\\d+)x(\\d+)\\)");
  ASSERT_TRUE(std::regex_search(text, rect, screenshot_line)) << text;
  const int x0 = std::stoi(rect[3]), y0 = std::stoi(rect[4]);
  ASSERT_EQ(std::stoi(rect[5]), 320);
  ASSERT_EQ(std::stoi(rect[6]), 240);
  const std::vector<uint8_t> shot = read_rgb8(window, width, height);
  ASSERT_EQ(width, std::stoi(rect[1]));
  ASSERT_GE(x0, 0);
  ASSERT_LE(x0 + 320, width);

  // The shader's sRGB (GPU pow) may round a level differently from
  // display_value's std::pow.
  int worst = 0;
  double total = 0;
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320 * 3; ++x) {
      const int a = shot[(size_t(y0 + y) * width + x0) * 3 + x];
      const int b = expected[size_t(y) * 320 * 3 + x];
      worst = std::max(worst, std::abs(a - b));
      total += std::abs(a - b);
    }
  }
  EXPECT_LE(worst, 2);
  EXPECT_LT(total / (320.0 * 240 * 3), 0.1);

  // The panel is in the picture too: the right edge is not the background.
  int panel_pixels = 0;
  for (int y = 0; y < height; ++y) {
    for (int x = width - 400; x < width; ++x) {
      panel_pixels += shot[(size_t(y) * width + x) * 3] > 90;
    }
  }
  EXPECT_GT(panel_pixels, 1000) << "no panel text in the screenshot";

  std::smatch timing;
  if (std::regex_search(text, timing, std::regex("longest UI frame while rendering [^\n]*"))) {
    std::cout << "[ info ] " << timing.str() << "\n";
  }
}

// Refinement: with the camera still, passes of 2, 4, 8 spp follow the 2-spp
// frame, and the last is the headless render of 8 spp, pixel for pixel.
TEST(GuiWindow, ARefinementPassIsTheHeadlessRenderOfItsSamples) {
  if (!std::getenv("DISPLAY") && !on_path("xvfb-run")) GTEST_SKIP() << "no DISPLAY, no xvfb-run";
  const fs::path dir = temp_dir("refine");
  const fs::path exported = dir / "export.png", log = dir / "log.txt";
  const fs::path script = write_file(dir / "script.txt", std::string(kScriptedMoves) +
                                                             "set refine 8\n"
                                                             "wait 60\n"
                                                             "export " +
                                                             exported.string() + "\nquit\n");
  const std::vector<std::string> scene_args = kWindowScene;
  std::vector<std::string> args = scene_args;
  args.insert(args.end(), {"--spp", "2", "--gui-script", script.string(), "--window", "800x600"});
  const int status = run_display_server(args, log);
  const std::string text = read_text(log);
  if (status == 3) GTEST_SKIP() << "no OpenGL 3.3 display:\n" << text;
  ASSERT_EQ(status, 0) << text;
  ASSERT_TRUE(fs::exists(exported)) << text;
  for (const char* pass : {"depth 3, 2 spp)", "depth 3, 4 spp)", "depth 3, 8 spp)"}) {
    EXPECT_NE(text.find(pass), std::string::npos) << "no refined frame of " << pass << ":\n"
                                                  << text;
  }
  EXPECT_EQ(text.find(" 16 spp)"), std::string::npos) << text;

  std::vector<std::string> headless_args = scene_args;
  headless_args.insert(headless_args.end(), {"--spp", "8"});
  const std::vector<uint8_t> expected = headless_rgb8(headless_args, dir);
  ASSERT_EQ(expected.size(), size_t{320} * 240 * 3);
  int width = 0, height = 0;
  EXPECT_EQ(read_rgb8(exported, width, height), expected) << "the last pass is the 8-spp frame";
}

}  // namespace
}  // namespace dtracer
