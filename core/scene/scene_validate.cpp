#include "core/scene/scene_validate.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <glm/geometric.hpp>
#include <string>

#include "core/util/error.h"

namespace dtracer {
namespace {

// r + t may exceed 1 by float rounding of values that add up to 1 in decimal.
constexpr float kFractionSumSlack = 1e-6f;
// Face normals are stored normalized; this allows for float rounding only.
constexpr float kUnitLengthSlack = 1e-3f;
// Below this sine between up and the view direction the camera has no basis.
constexpr float kMinUpSine = 1e-6f;
constexpr size_t kMaxNamesInWarning = 5;

std::string format_number(float value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

std::string format_vec3(const glm::vec3& v) {
  return format_number(v.x) + " " + format_number(v.y) + " " + format_number(v.z);
}

bool is_finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

bool is_finite(const glm::vec2& v) {
  return std::isfinite(v.x) && std::isfinite(v.y);
}

bool is_nonnegative_colour(const glm::vec3& v) {
  return is_finite(v) && v.x >= 0.0f && v.y >= 0.0f && v.z >= 0.0f;
}

bool is_fraction(float f) {
  return std::isfinite(f) && f >= 0.0f && f <= 1.0f;
}

std::string in_quotes(const std::string& name) {
  return "'" + name + "'";
}

[[noreturn]] void fail(const std::string& what, const std::string& problem) {
  throw InputError("scene: " + what + ": " + problem);
}

void validate_vertex_arrays(const Scene& scene) {
  const size_t count = scene.vertices.size();
  for (size_t i = 0; i < count; ++i) {
    if (!is_finite(scene.vertices[i])) fail("vertex " + std::to_string(i), "non-finite position");
    if (!within_coordinate_range(scene.vertices[i])) {
      fail("vertex " + std::to_string(i), "position " + format_vec3(scene.vertices[i]) +
                                              " beyond +-1e18, where rays cannot be traced");
    }
  }
  if (!scene.vertex_normals.empty() && scene.vertex_normals.size() != count) {
    fail("vertex_normals", "length differs from vertices");
  }
  for (size_t i = 0; i < scene.vertex_normals.size(); ++i) {
    if (!is_finite(scene.vertex_normals[i])) {
      fail("vertex " + std::to_string(i), "non-finite normal");
    }
  }
  if (!scene.texcoords.empty() && scene.texcoords.size() != count) {
    fail("texcoords", "length differs from vertices");
  }
  for (size_t i = 0; i < scene.texcoords.size(); ++i) {
    if (!is_finite(scene.texcoords[i])) {
      fail("vertex " + std::to_string(i), "non-finite texture coordinate");
    }
  }
}

void validate_face_arrays(const Scene& scene) {
  const size_t count = scene.faces.size();
  if (scene.face_normals.size() != count) fail("face_normals", "length differs from faces");
  if (scene.face_materials.size() != count) fail("face_materials", "length differs from faces");
  if (!scene.face_smooth.empty() && scene.face_smooth.size() != count) {
    fail("face_smooth", "length differs from faces");
  }
  const bool any_smooth =
      std::any_of(scene.face_smooth.begin(), scene.face_smooth.end(), [](uint8_t s) { return s; });
  if (any_smooth && scene.vertex_normals.empty()) {
    fail("face_smooth", "smooth faces but no vertex normals");
  }
}

void validate_face(const Scene& scene, size_t face) {
  const std::string what = "face " + std::to_string(face);
  const glm::uvec3& corners = scene.faces[face];
  for (int c = 0; c < 3; ++c) {
    if (corners[c] >= scene.vertices.size()) {
      fail(what, "vertex index " + std::to_string(corners[c]) + " out of range (" +
                     std::to_string(scene.vertices.size()) + " vertices)");
    }
  }
  const glm::vec3& normal = scene.face_normals[face];
  if (!is_finite(normal) || std::abs(glm::length(normal) - 1.0f) > kUnitLengthSlack) {
    fail(what, "normal " + format_vec3(normal) + " is not a unit vector");
  }
  if (scene.face_materials[face] >= scene.materials.size()) {
    fail(what, "material index " + std::to_string(scene.face_materials[face]) + " out of range (" +
                   std::to_string(scene.materials.size()) + " materials)");
  }
}

void validate_objects(const Scene& scene) {
  for (const Object& object : scene.objects) {
    const uint64_t end = uint64_t{object.first_face} + object.face_count;
    if (object.face_count == 0 || end > scene.faces.size()) {
      fail("object " + in_quotes(object.name), "face range out of bounds");
    }
  }
}

void validate_lights(const Scene& scene) {
  for (const PointLight& light : scene.lights) {
    const std::string problem = point_light_problem(light);
    if (!problem.empty()) fail("light " + in_quotes(light.name), problem);
  }
  for (const AreaLight& light : scene.area_lights) {
    const std::string what = "area light " + in_quotes(light.name);
    const std::string problem = area_light_power_problem(light.power);
    if (!problem.empty()) fail(what, problem);
    for (uint32_t face : light.faces) {
      if (face >= scene.faces.size()) fail(what, "face index out of range");
    }
    const std::string sampling_problem = area_light_problem(scene, light);
    if (!sampling_problem.empty()) fail(what, sampling_problem);
  }
}

void validate_cameras(const Scene& scene) {
  for (const Camera& camera : scene.cameras) {
    const std::string problem = camera_problem(camera);
    if (!problem.empty()) fail("camera " + in_quotes(camera.name), problem);
  }
  if (scene.active_camera < -1 ||
      scene.active_camera >= static_cast<int64_t>(scene.cameras.size())) {
    fail("active_camera", "index out of range");
  }
}

// One warning for all scaled materials: real files have dozens of them. (The
// list is appended to: GCC 12 warns falsely, -Wrestrict, about " " + string.)
void clamp_energy(Scene& scene, LoadReport& report) {
  std::string list;
  size_t count = 0;
  for (Material& material : scene.materials) {
    const glm::vec3 sum = material.diffuse + material.specular;
    const float peak = std::max({sum.x, sum.y, sum.z});
    if (!(peak > 1.0f) || !std::isfinite(peak)) continue;
    material.diffuse /= peak;
    material.specular /= peak;
    if (++count <= kMaxNamesInWarning) {
      list.append(" ").append(in_quotes(material.name)).append(" (");
      list.append(format_number(peak)).append(")");
    }
  }
  if (count == 0) return;
  report.warnings.push_back("max(kd + ks) > 1 in " + std::to_string(count) +
                            " materials, kd and ks scaled to conserve energy:" + list +
                            (count > kMaxNamesInWarning ? " ..." : ""));
}

void resolve_area_lights(Scene& scene) {
  for (AreaLight& light : scene.area_lights) {
    light.faces.clear();
    for (const Object& object : scene.objects) {
      if (object.name != light.name) continue;
      for (uint32_t i = 0; i < object.face_count; ++i) light.faces.push_back(object.first_face + i);
    }
    if (light.faces.empty()) fail("area light " + in_quotes(light.name), "no object of that name");
  }
}

}  // namespace

std::string material_problem(const Material& m) {
  if (!is_nonnegative_colour(m.diffuse)) return "diffuse " + format_vec3(m.diffuse) + " not >= 0";
  if (!is_nonnegative_colour(m.specular)) {
    return "specular " + format_vec3(m.specular) + " not >= 0";
  }
  if (!std::isfinite(m.exponent) || m.exponent < 0.0f) {
    return "exponent " + format_number(m.exponent) + " not >= 0";
  }
  if (!is_fraction(m.reflection))
    return "reflection " + format_number(m.reflection) + " not in [0, 1]";
  if (!is_fraction(m.refraction))
    return "refraction " + format_number(m.refraction) + " not in [0, 1]";
  if (m.reflection + m.refraction > 1.0f + kFractionSumSlack) {
    return "reflection + refraction = " + format_number(m.reflection + m.refraction) + " > 1";
  }
  if (!std::isfinite(m.ior) || m.ior <= 0.0f) return "ior " + format_number(m.ior) + " not > 0";
  return {};
}

std::string camera_problem(const Camera& c) {
  if (!is_finite(c.position) || !is_finite(c.target) || !is_finite(c.up)) {
    return "non-finite position, target or up";
  }
  if (!within_coordinate_range(c.position)) {
    return "position " + format_vec3(c.position) + " beyond +-1e18, where rays cannot be traced";
  }
  if (!(c.fov_degrees > 0.0f && c.fov_degrees < 180.0f)) {
    return "fov " + format_number(c.fov_degrees) + " not in (0, 180) degrees";
  }
  const glm::vec3 view = c.target - c.position;
  if (!(glm::length(view) > 0.0f)) return "target equals position";
  if (!(glm::length(c.up) > 0.0f)) return "up is zero";
  if (!(glm::length(glm::cross(glm::normalize(view), glm::normalize(c.up))) > kMinUpSine)) {
    return "up " + format_vec3(c.up) + " is parallel to the view direction";
  }
  return {};
}

std::string point_light_problem(const PointLight& light) {
  if (!is_finite(light.position)) return "non-finite position";
  if (!within_coordinate_range(light.position)) {
    return "position " + format_vec3(light.position) + " beyond +-1e18, where rays cannot be traced";
  }
  if (!is_nonnegative_colour(light.intensity)) {
    return "color " + format_vec3(light.intensity) + " not >= 0";
  }
  return {};
}

std::string area_light_power_problem(float power) {
  if (!std::isfinite(power) || power < 0.0f)
    return "intensity " + format_number(power) + " not >= 0";
  return {};
}

void validate_scene(const Scene& scene) {
  validate_vertex_arrays(scene);
  validate_face_arrays(scene);
  for (size_t face = 0; face < scene.faces.size(); ++face) validate_face(scene, face);
  for (const Material& material : scene.materials) {
    const std::string problem = material_problem(material);
    if (!problem.empty()) fail("material " + in_quotes(material.name), problem);
  }
  validate_objects(scene);
  validate_lights(scene);
  validate_cameras(scene);
}

std::string area_light_problem(const Scene& scene, const AreaLight& light) {
  if (light.faces.empty()) return "has no faces";
  float total = 0.0f;
  for (uint32_t face : light.faces) {
    const float area = triangle_area(scene, face);
    if (!std::isfinite(area)) return "face " + std::to_string(face) + " has a non-finite area";
    total += area;
  }
  if (!(total > 0.0f) || !std::isfinite(total)) {
    return "total area " + std::to_string(total) + " is not a positive finite number";
  }
  return "";
}

void finalize_scene(Scene& scene, LoadReport& report) {
  clamp_energy(scene, report);
  resolve_area_lights(scene);
  validate_scene(scene);
}

}  // namespace dtracer
