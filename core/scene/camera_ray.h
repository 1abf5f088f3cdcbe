// Pinhole camera per SCENE-CONVENTIONS.md: pixel (0,0) is the top-left corner,
// x grows right, y grows down, vertical field of view, aspect = W / H.
#pragma once

#include <cmath>
#include <cstdint>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <glm/vec3.hpp>

namespace dtracer {

// The camera as a frame is rendered with it (and as RENDER ships it).
struct CameraView {
  glm::vec3 position{0.0f};
  glm::vec3 target{0.0f, 1.0f, 0.0f};
  glm::vec3 up{0.0f, 0.0f, 1.0f};
  float vertical_fov_degrees = 45.0f;
};

// Precomputed basis: a ray through image point (x, y) in pixel units has
// direction forward + (x - W/2) * right_step - (y - H/2) * up_step.
class CameraRays {
 public:
  CameraRays(const CameraView& camera, uint32_t width, uint32_t height) : origin_(camera.position) {
    const glm::vec3 forward = glm::normalize(camera.target - camera.position);
    const glm::vec3 right = glm::normalize(glm::cross(forward, camera.up));
    const glm::vec3 up = glm::cross(right, forward);
    const float half_height = std::tan(glm::radians(camera.vertical_fov_degrees) * 0.5f);
    const float pixel_size = 2.0f * half_height / static_cast<float>(height);
    forward_ = forward;
    right_step_ = right * pixel_size;
    down_step_ = -up * pixel_size;
    half_width_ = 0.5f * static_cast<float>(width);
    half_height_px_ = 0.5f * static_cast<float>(height);
  }

  const glm::vec3& origin() const { return origin_; }

  // Unnormalized direction through image point (x, y), pixel units.
  glm::vec3 direction(float x, float y) const {
    return forward_ + (x - half_width_) * right_step_ + (y - half_height_px_) * down_step_;
  }

 private:
  glm::vec3 origin_;
  glm::vec3 forward_{}, right_step_{}, down_step_{};
  float half_width_ = 0.0f, half_height_px_ = 0.0f;
};

}  // namespace dtracer
