#include "server/display/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace dtracer {
namespace {

// Rodrigues' rotation of v about the unit axis k.
glm::vec3 rotate(glm::vec3 v, glm::vec3 k, float degrees) {
  const float a = glm::radians(degrees);
  const float c = std::cos(a), s = std::sin(a);
  return v * c + glm::cross(k, v) * s + k * glm::dot(k, v) * (1.0f - c);
}

}  // namespace

float scene_size(const Scene& scene) {
  if (scene.vertices.empty()) return 1.0f;
  glm::vec3 lo = scene.vertices.front(), hi = lo;
  for (const glm::vec3& v : scene.vertices) {
    lo = glm::min(lo, v);
    hi = glm::max(hi, v);
  }
  const float size = glm::length(hi - lo);
  return size > 0.0f && std::isfinite(size) ? size : 1.0f;
}

CameraController::CameraController(const CameraView& home, float scene_size)
    : home_(home), camera_(home), scene_size_(scene_size) {
  home_.up = glm::normalize(home_.up);
  camera_.up = home_.up;
}

void CameraController::set(const CameraView& camera) {
  camera_ = camera;
  camera_.up = home_.up;
}

void CameraController::set_fov(float degrees) {
  camera_.vertical_fov_degrees = std::clamp(degrees, 1.0f, 170.0f);
}

void CameraController::move(glm::vec3 amount) {
  const glm::vec3 forward = glm::normalize(camera_.target - camera_.position);
  const glm::vec3 right = glm::normalize(glm::cross(forward, camera_.up));
  const glm::vec3 delta =
      (amount.x * right + amount.y * camera_.up + amount.z * forward) * scene_size_;
  camera_.position += delta;
  camera_.target += delta;
}

void CameraController::pan(float right_amount, float up_amount) {
  const glm::vec3 forward = glm::normalize(camera_.target - camera_.position);
  const glm::vec3 right = glm::normalize(glm::cross(forward, camera_.up));
  const glm::vec3 up = glm::cross(right, forward);
  const glm::vec3 delta = (right_amount * right + up_amount * up) * scene_size_;
  camera_.position += delta;
  camera_.target += delta;
}

float CameraController::limit_pitch(glm::vec3 direction, float pitch_degrees) const {
  // Elevation of `direction` above the horizon, in degrees; keep it inside
  // (-89, 89) after the pitch.
  const float elevation = glm::degrees(
      std::asin(std::clamp(glm::dot(glm::normalize(direction), camera_.up), -1.0f, 1.0f)));
  return std::clamp(elevation + pitch_degrees, -89.0f, 89.0f) - elevation;
}

void CameraController::look(float yaw_degrees, float pitch_degrees) {
  glm::vec3 view = camera_.target - camera_.position;
  const glm::vec3 right = glm::normalize(glm::cross(view, camera_.up));
  view = rotate(view, right, limit_pitch(view, pitch_degrees));
  view = rotate(view, camera_.up, yaw_degrees);
  camera_.target = camera_.position + view;
}

void CameraController::orbit(float yaw_degrees, float pitch_degrees) {
  glm::vec3 offset = camera_.position - camera_.target;  // target -> eye
  const glm::vec3 right = glm::normalize(glm::cross(camera_.target - camera_.position, camera_.up));
  // Raising the eye is pitching the eye's offset towards up, about -right.
  offset = rotate(offset, -right, limit_pitch(offset, pitch_degrees));
  offset = rotate(offset, camera_.up, yaw_degrees);
  camera_.position = camera_.target + offset;
}

void CameraController::dolly(float factor) {
  const glm::vec3 offset = camera_.position - camera_.target;
  const float distance = glm::length(offset);
  const float wanted = std::max(distance * factor, 1e-3f * scene_size_);
  camera_.position = camera_.target + offset * (wanted / distance);
}

}  // namespace dtracer
