#include "core/scene/camera_path.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/util/error.h"

namespace dtracer {
namespace {

constexpr size_t kFieldCount = 8;  // t px py pz tx ty tz fov
constexpr const char* kFieldNames[kFieldCount] = {"t", "px", "py", "pz", "tx", "ty", "tz", "fov"};

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const size_t start = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

double parse_number(std::string_view word, const char* field, const std::string& where) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (error != std::errc() || end != word.data() + word.size() || !std::isfinite(value)) {
    throw InputError(where + ": " + field + " '" + std::string(word) + "' is not a finite number");
  }
  return value;
}

ControlPoint parse_point(std::string_view line, const std::string& where) {
  const std::vector<std::string_view> words = split_words(line);
  if (words.size() != kFieldCount) {
    throw InputError(where + ": expected 8 numbers 't px py pz tx ty tz fov', found " +
                     std::to_string(words.size()));
  }
  double v[kFieldCount];
  for (size_t i = 0; i < kFieldCount; ++i) v[i] = parse_number(words[i], kFieldNames[i], where);
  ControlPoint point;
  point.time = v[0];
  point.position = glm::vec3(v[1], v[2], v[3]);
  point.target = glm::vec3(v[4], v[5], v[6]);
  point.fov_degrees = static_cast<float>(v[7]);
  if (!(point.fov_degrees > 0.0f && point.fov_degrees < 180.0f)) {
    throw InputError(where + ": fov " + std::string(words[7]) + " is not in (0, 180) degrees");
  }
  if (point.position == point.target) {
    throw InputError(where + ": position and target are the same point");
  }
  return point;
}

// Hermite basis on one segment, s in [0, 1], tangents already scaled by the
// segment's duration. At s = 0 and s = 1 the result is exactly a or b.
glm::vec3 hermite(glm::vec3 a, glm::vec3 ta, glm::vec3 b, glm::vec3 tb, float s) {
  const float s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * a + (s3 - 2 * s2 + s) * ta + (-2 * s3 + 3 * s2) * b +
         (s3 - s2) * tb;
}

// d(value)/dt at point i, from its neighbours (one-sided at the ends).
template <typename Get>
glm::vec3 tangent(const std::vector<ControlPoint>& p, size_t i, Get get) {
  const size_t lo = i == 0 ? 0 : i - 1;
  const size_t hi = i + 1 == p.size() ? i : i + 1;
  return (get(p[hi]) - get(p[lo])) / static_cast<float>(p[hi].time - p[lo].time);
}

template <typename Get>
glm::vec3 spline(const std::vector<ControlPoint>& p, size_t i, float s, Get get) {
  const float duration = static_cast<float>(p[i + 1].time - p[i].time);
  return hermite(get(p[i]), tangent(p, i, get) * duration, get(p[i + 1]),
                 tangent(p, i + 1, get) * duration, s);
}

}  // namespace

CameraPath load_camera_path(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot be read");
  CameraPath result;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string_view content = std::string_view(line).substr(0, line.find('#'));
    if (split_words(content).empty()) continue;
    const std::string where = path.string() + ":" + std::to_string(number);
    ControlPoint point = parse_point(content, where);
    if (!result.points.empty() && !(point.time > result.points.back().time)) {
      std::ostringstream message;
      message << where << ": time " << point.time << " does not come after the previous "
              << result.points.back().time;
      throw InputError(message.str());
    }
    result.points.push_back(point);
  }
  return result;
}

void save_camera_path(const std::filesystem::path& path, const CameraPath& camera_path) {
  std::ofstream out(path);
  out.precision(std::numeric_limits<double>::max_digits10);
  out << "# dtracer camera path: t px py pz tx ty tz fov (seconds, scene space, vertical "
         "degrees)\n";
  for (const ControlPoint& p : camera_path.points) {
    // Floats go through double: max_digits10 of double is enough to read a
    // float back exactly.
    out << p.time << ' ' << double{p.position.x} << ' ' << double{p.position.y} << ' '
        << double{p.position.z} << ' ' << double{p.target.x} << ' ' << double{p.target.y} << ' '
        << double{p.target.z} << ' ' << double{p.fov_degrees} << '\n';
  }
  out.close();
  if (!out) throw std::runtime_error(path.string() + ": cannot be written");
}

CameraView camera_at(const CameraPath& camera_path, double t, glm::vec3 up) {
  const std::vector<ControlPoint>& p = camera_path.points;
  if (p.empty()) throw std::invalid_argument("camera_at: the camera path has no control points");
  CameraView frame;
  frame.up = up;
  if (p.size() == 1 || t <= p.front().time || t >= p.back().time) {
    const ControlPoint& end = t >= p.back().time ? p.back() : p.front();
    frame.position = end.position;
    frame.target = end.target;
    frame.vertical_fov_degrees = end.fov_degrees;
    return frame;
  }
  // Segment i spans [t_i, t_{i+1}) with t_i <= t: a time equal to a control
  // point's lands at s = 0 of its segment, which returns that point exactly.
  const auto after = std::upper_bound(p.begin(), p.end(), t,
                                      [](double t, const ControlPoint& q) { return t < q.time; });
  const size_t i = static_cast<size_t>(after - p.begin()) - 1;
  const float s = static_cast<float>((t - p[i].time) / (p[i + 1].time - p[i].time));
  frame.position = spline(p, i, s, [](const ControlPoint& q) { return q.position; });
  frame.target = spline(p, i, s, [](const ControlPoint& q) { return q.target; });
  frame.vertical_fov_degrees = p[i].fov_degrees + s * (p[i + 1].fov_degrees - p[i].fov_degrees);
  return frame;
}

void insert_control_point(CameraPath& camera_path, const ControlPoint& point) {
  auto& p = camera_path.points;
  const auto at = std::lower_bound(p.begin(), p.end(), point.time,
                                   [](const ControlPoint& q, double t) { return q.time < t; });
  if (at != p.end() && at->time == point.time) {
    *at = point;
  } else {
    p.insert(at, point);
  }
}

}  // namespace dtracer
