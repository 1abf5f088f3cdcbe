#include "server/app/sequence.h"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>

#include "core/util/error.h"
#include "tests/support/command.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

CameraPath three_points() {
  CameraPath path;
  path.points = {{0.0, {0, -6, 2}, {0, 0, 0.5f}, 40.0f},
                 {1.0, {3, -5, 2}, {0, 0, 0.5f}, 40.0f},
                 {2.0, {5, -2, 3}, {0, 0, 0.5f}, 50.0f}};
  return path;
}

TEST(Sequence, FramesModeRendersEveryControlPointAsItIs) {
  const auto frames = plan_sequence(three_points(), ServerCommand::Mode::kFrames, 25, {0, 0, 1});
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[2].index, 2u);
  EXPECT_EQ(frames[2].camera.position, glm::vec3(5, -2, 3));
  EXPECT_EQ(frames[2].camera.vertical_fov_degrees, 50.0f);
}

TEST(Sequence, AnimationModeStepsByOneOverFpsThroughTheEnd) {
  const auto frames = plan_sequence(three_points(), ServerCommand::Mode::kAnimation, 10, {0, 0, 1});
  ASSERT_EQ(frames.size(), 21u);  // t = 0, 0.1, ..., 2.0
  EXPECT_EQ(frames[10].camera.position, glm::vec3(3, -5, 2));  // through the control point
  EXPECT_NEAR(frames[20].camera.vertical_fov_degrees, 50.0f, 1e-4f);
  EXPECT_NEAR(frames[5].camera.vertical_fov_degrees, 40.0f, 1e-4f);
}

TEST(Sequence, FrameFileNumbersPatternsAndRefusesOthers) {
  EXPECT_EQ(frame_file("out/frame_%04d.exr", 7), fs::path("out/frame_0007.exr"));
  EXPECT_EQ(frame_file("f%d.png", 123), fs::path("f123.png"));
  EXPECT_EQ(frame_file("still.png", 5), fs::path("still.png"));
  EXPECT_THROW(frame_file("f_%s.png", 1), InputError);
  EXPECT_THROW(frame_file("f_%d_%d.png", 1), InputError);
}

// The real binary: a 3-frame sequence, then --resume redoes only the missing one.
TEST(Sequence, HeadlessAnimationIsWrittenAndResumed) {
  const fs::path dir = fs::temp_directory_path() / ("dtracer_seq_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "cam.txt") << "# t px py pz tx ty tz fov\n"
                                    "0 0 -6.5 2.2 0 0 0.7 40\n1 3 -5 2.5 0 0 0.7 40\n"
                                    "2 5 -2 3 0 0 0.7 45\n";
  const std::string scenes = std::string(DTRACER_SOURCE_DIR) + "/scenes/whitted/";
  const std::string command = std::string(DTRACER_SERVER_EXE) + " " + scenes + "whitted.3ds " +
                              scenes + "whitted.cfg 40 30 --headless --local-clients 2 --path " +
                              (dir / "cam.txt").string() + " --mode frames -o " +
                              (dir / "f_%04d.exr").string() + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(fs::exists(dir / ("f_000" + std::to_string(i) + ".exr")));
  const auto kept = fs::last_write_time(dir / "f_0000.exr");
  fs::remove(dir / "f_0001.exr");
  const auto [status, output] = test::run_command(command + " --resume");
  EXPECT_EQ(status, 0) << output;
  EXPECT_TRUE(fs::exists(dir / "f_0001.exr"));
  EXPECT_EQ(fs::last_write_time(dir / "f_0000.exr"), kept);
  EXPECT_NE(output.find("2 of 3 frame(s) already on disk"), std::string::npos) << output;
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos);
  }
  fs::remove_all(dir);
}

// Frames are written while the next one renders; a write that fails still
// stops the sequence with an error naming the file, not a hang or exit 0,
// the last frame's too (here the only one: a path of one point).
TEST(Sequence, AFrameThatCannotBeWrittenStopsTheSequence) {
  const fs::path dir = fs::temp_directory_path() / ("dtracer_seq_fail_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "cam.txt") << "0 0 -6.5 2.2 0 0 0.7 40\n";
  std::ofstream(dir / "blocker") << "a file where the frames' directory should be\n";
  const std::string scenes = std::string(DTRACER_SOURCE_DIR) + "/scenes/whitted/";
  const std::string command = std::string(DTRACER_SERVER_EXE) + " " + scenes + "whitted.3ds " +
                              scenes + "whitted.cfg 40 30 --headless --local-clients 1 --path " +
                              (dir / "cam.txt").string() + " --mode animation --fps 4 -o " +
                              (dir / "blocker" / "f_%04d.bmp").string() + " 2>&1";
  const auto [status, output] = test::run_command(command);
  EXPECT_NE(status, 0) << output;
  EXPECT_NE(output.find((dir / "blocker").string()), std::string::npos) << output;
  fs::remove_all(dir);
}

// Real time: the frame count is not known in advance, so each frame's line
// counts the frames so far alone, and the ETA is what is left of the path's
// wall time (here 1 s, so never more than 00:00:01), not a count of frames
// still to come (which had wrapped around to nonsense).
TEST(Sequence, RealTimeProgressCountsFramesAndThePathsTimeLeft) {
  const fs::path dir = fs::temp_directory_path() / ("dtracer_seq_rt_" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "cam.txt") << "0 0 -6.5 2.2 0 0 0.7 40\n1 3 -5 2.5 0 0 0.7 40\n";
  const std::string scenes = std::string(DTRACER_SOURCE_DIR) + "/scenes/whitted/";
  const auto [status, output] = test::run_command(
      std::string(DTRACER_SERVER_EXE) + " " + scenes + "whitted.3ds " + scenes +
      "whitted.cfg 40 30 --headless --local-clients 1 --path " + (dir / "cam.txt").string() +
      " --mode realtime -o " + (dir / "f_%04d.bmp").string() + " 2>&1");
  ASSERT_EQ(status, 0) << output;
  const std::regex line(R"(frame (\d+) \((\d+)\) in .*, ETA (\d+):(\d+):(\d+))");
  int lines = 0;
  for (std::sregex_iterator m(output.begin(), output.end(), line), end; m != end; ++m, ++lines) {
    EXPECT_EQ(std::stoi((*m)[2]), std::stoi((*m)[1]) + 1) << m->str();
    const int left = std::stoi((*m)[3]) * 3600 + std::stoi((*m)[4]) * 60 + std::stoi((*m)[5]);
    EXPECT_LE(left, 1) << m->str();
  }
  EXPECT_GT(lines, 0) << output;
  EXPECT_EQ(output.find("/0)"), std::string::npos) << output;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dtracer
