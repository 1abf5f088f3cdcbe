// Camera paths: timed control points that both the desktop display (its
// animation panel) and the headless farm read. The file format is text:
//   # comment
//   t px py pz tx ty tz fov
// one control point per line (time in seconds, eye position, look-at target,
// vertical field of view in degrees), times strictly increasing.
#pragma once

#include <filesystem>
#include <glm/vec3.hpp>
#include <vector>

#include "core/scene/camera_ray.h"

namespace dtracer {

struct ControlPoint {
  double time = 0.0;  // seconds
  glm::vec3 position{0.0f};
  glm::vec3 target{0.0f, 1.0f, 0.0f};
  float fov_degrees = 45.0f;  // vertical, full angle
  bool operator==(const ControlPoint&) const = default;
};

struct CameraPath {
  std::vector<ControlPoint> points;  // sorted by strictly increasing time
  bool operator==(const CameraPath&) const = default;

  double start() const { return points.empty() ? 0.0 : points.front().time; }
  double end() const { return points.empty() ? 0.0 : points.back().time; }
};

// Throws InputError("<file>:<line>: <problem>") for a malformed line, a value
// out of range, or times that do not increase; "<file>: ..." if unreadable.
CameraPath load_camera_path(const std::filesystem::path& path);

// Writes every number with enough digits to read back bit for bit. Throws
// std::runtime_error naming the file if it cannot be written.
void save_camera_path(const std::filesystem::path& path, const CameraPath& camera_path);

// The camera at time t: Catmull-Rom through the positions and through the
// targets, linear in fov. Points may be unevenly spaced in time, so the
// tangent at point i is (p[i+1] - p[i-1]) / (t[i+1] - t[i-1]) (the speed
// there, not a per-segment constant); at the two ends it is the one-sided
// difference. t outside the path's times is clamped to its ends. Throws
// std::invalid_argument on an empty path.
CameraView camera_at(const CameraPath& camera_path, double t, glm::vec3 up);

// Inserts a point in time order; a point at the same time is replaced.
void insert_control_point(CameraPath& camera_path, const ControlPoint& point);

}  // namespace dtracer
