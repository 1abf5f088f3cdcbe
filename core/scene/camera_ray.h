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
  struct Basis {
    glm::vec3 forward{}, right_step{}, down_step{};
    float half_width = 0.0f, half_height = 0.0f;  // pixels
  };

  CameraRays(const CameraView& camera, uint32_t width, uint32_t height) : origin_(camera.position) {
    const glm::vec3 forward = glm::normalize(camera.target - camera.position);
    const glm::vec3 right = glm::normalize(glm::cross(forward, camera.up));
    const glm::vec3 up = glm::cross(right, forward);
    const float half_height = std::tan(glm::radians(camera.vertical_fov_degrees) * 0.5f);
    const float pixel_size = 2.0f * half_height / static_cast<float>(height);
    basis_.forward = forward;
    basis_.right_step = right * pixel_size;
    basis_.down_step = -up * pixel_size;
    basis_.half_width = 0.5f * static_cast<float>(width);
    basis_.half_height = 0.5f * static_cast<float>(height);
  }

  const glm::vec3& origin() const { return origin_; }
  // For computing eight directions at once, with direction()'s operations.
  const Basis& basis() const { return basis_; }

  // Unnormalized direction through image point (x, y), pixel units.
  glm::vec3 direction(float x, float y) const {
    const Basis& b = basis_;
    return b.forward + (x - b.half_width) * b.right_step + (y - b.half_height) * b.down_step;
  }

 private:
  glm::vec3 origin_;
  Basis basis_;
};

}  // namespace dtracer
