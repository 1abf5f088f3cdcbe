#include "core/scene/camera_path.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "core/util/error.h"

namespace dtracer {
namespace {

// Files removed when the test program exits.
std::filesystem::path temp_file(const std::string& name, const std::string& text) {
  struct Cleanup {
    std::vector<std::filesystem::path> files;
    ~Cleanup() {
      for (const auto& file : files) std::filesystem::remove(file);
    }
  };
  static Cleanup cleanup;
  const auto path = std::filesystem::temp_directory_path() /
                    ("dtracer_camera_path_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(path) << text;
  cleanup.files.push_back(path);
  return path;
}

CameraPath three_points() {
  CameraPath path;
  path.points = {{0.0, {0, -6.5f, 2.2f}, {0, 0, 0.7f}, 40.0f},
                 {1.5, {3.1f, -5, 2}, {0.1f, 0.2f, 0.7f}, 30.0f},
                 {4.0, {5, 1.0f / 3.0f, 3}, {0, 0, 1}, 60.0f}};
  return path;
}

// Loads `text` and returns the InputError's message ("" if none was thrown).
std::string load_error(const std::string& text) {
  const auto path = temp_file("bad.txt", text);
  try {
    load_camera_path(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(CameraPath, SaveThenLoadIsBitIdentical) {
  const CameraPath path = three_points();
  const auto file = temp_file("round.txt", "");
  save_camera_path(file, path);
  EXPECT_EQ(load_camera_path(file), path);
}

TEST(CameraPath, ReadsCommentsAndBlankLines) {
  const auto file =
      temp_file("comments.txt", "# header\n\n  0 1 2 3 4 5 6 45  # inline\n\t2.5 1 2 3 0 0 0 50\n");
  const CameraPath path = load_camera_path(file);
  ASSERT_EQ(path.points.size(), 2u);
  EXPECT_EQ(path.points[1].time, 2.5);
  EXPECT_EQ(path.points[0].target, glm::vec3(4, 5, 6));
  EXPECT_EQ(path.points[1].fov_degrees, 50.0f);
}

TEST(CameraPath, InterpolationPassesThroughControlPoints) {
  const CameraPath path = three_points();
  const glm::vec3 up(0, 0, 1);
  for (const ControlPoint& p : path.points) {
    const CameraView c = camera_at(path, p.time, up);
    EXPECT_EQ(c.position, p.position) << "t = " << p.time;
    EXPECT_EQ(c.target, p.target) << "t = " << p.time;
    EXPECT_EQ(c.vertical_fov_degrees, p.fov_degrees) << "t = " << p.time;
    EXPECT_EQ(c.up, up);
  }
}

TEST(CameraPath, ClampsOutsideItsTimes) {
  const CameraPath path = three_points();
  EXPECT_EQ(camera_at(path, -3.0, {0, 0, 1}).position, path.points.front().position);
  EXPECT_EQ(camera_at(path, 99.0, {0, 0, 1}).target, path.points.back().target);
}

TEST(CameraPath, FovIsLinearAndPositionSmooth) {
  const CameraPath path = three_points();
  EXPECT_FLOAT_EQ(camera_at(path, 0.75, {0, 0, 1}).vertical_fov_degrees, 35.0f);
  // Continuity across the middle point, and a curve that moves between points.
  const glm::vec3 before = camera_at(path, 1.5 - 1e-4, {0, 0, 1}).position;
  const glm::vec3 after = camera_at(path, 1.5 + 1e-4, {0, 0, 1}).position;
  EXPECT_LT(glm::length(before - after), 1e-2f);
  const glm::vec3 mid = camera_at(path, 0.75, {0, 0, 1}).position;
  EXPECT_GT(mid.x, 0.0f);
  EXPECT_LT(mid.x, 3.1f);
}

TEST(CameraPath, StraightEvenlyTimedPointsGiveConstantSpeed) {
  // Collinear points at equal spacing: Catmull-Rom reproduces the line and
  // its parametrization exactly (no easing at interior points).
  CameraPath path;
  for (int i = 0; i < 4; ++i) {
    path.points.push_back({double(i), {float(i), 0, 0}, {float(i), 1, 0}, 45.0f});
  }
  EXPECT_NEAR(camera_at(path, 1.25, {0, 0, 1}).position.x, 1.25f, 1e-5f);
  EXPECT_NEAR(camera_at(path, 1.5, {0, 0, 1}).target.x, 1.5f, 1e-5f);
}

TEST(CameraPath, SinglePointIsConstant) {
  CameraPath path;
  path.points = {three_points().points[1]};
  EXPECT_EQ(camera_at(path, 10.0, {0, 0, 1}).position, path.points[0].position);
}

TEST(CameraPath, EmptyPathThrows) {
  EXPECT_THROW(camera_at(CameraPath{}, 0.0, {0, 0, 1}), std::invalid_argument);
}

TEST(CameraPath, InsertKeepsTimeOrderAndReplacesSameTime) {
  CameraPath path = three_points();
  insert_control_point(path, {1.0, {1, 1, 1}, {0, 0, 0}, 45.0f});
  insert_control_point(path, {4.0, {2, 2, 2}, {0, 0, 0}, 45.0f});
  ASSERT_EQ(path.points.size(), 4u);
  EXPECT_EQ(path.points[1].time, 1.0);
  EXPECT_EQ(path.points[3].position, glm::vec3(2, 2, 2));
}

TEST(CameraPath, ErrorsNameFileLineAndProblem) {
  const std::string file = "dtracer_camera_path_" + std::to_string(::getpid()) + "_bad.txt";
  EXPECT_NE(load_error("0 1 2 3 4 5 6\n").find(file + ":1: expected 8 numbers"), std::string::npos);
  EXPECT_NE(load_error("# c\n0 1 2 3 4 5 6 45\n1 1 2 x 4 5 6 45\n").find(":3: pz 'x'"),
            std::string::npos);
  EXPECT_NE(load_error("0 1 2 3 4 5 6 45\n0 1 2 3 4 5 6 45\n").find(":2: time 0 does not come"),
            std::string::npos);
  EXPECT_NE(load_error("0 1 2 3 4 5 6 180\n").find(":1: fov 180 is not in (0, 180)"),
            std::string::npos);
  EXPECT_NE(load_error("0 1 2 3 1 2 3 45\n").find(":1: position and target are the same"),
            std::string::npos);
  EXPECT_NE(load_error("0 1 2 3 4 5 6 nan\n").find(":1: fov 'nan' is not a finite"),
            std::string::npos);
  EXPECT_THROW(load_camera_path("/nonexistent/dir/path.txt"), InputError);
}

}  // namespace
}  // namespace dtracer
