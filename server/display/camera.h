// The interactive camera: fly (move, look) and orbit (around the target)
// moves on a CameraView. Distances are in units of the scene's size, so the
// same key or drag feels the same in a room and in a city. Pure and
// deterministic: a test replays the moves a GUI script made and gets the
// same camera bit for bit.
#pragma once

#include <glm/vec3.hpp>

#include "core/scene/camera_ray.h"
#include "core/scene/scene.h"

namespace dtracer {

// The diagonal of the scene's bounding box (1 for a scene without vertices).
float scene_size(const Scene& scene);

class CameraController {
 public:
  CameraController(const CameraView& home, float scene_size);

  const CameraView& camera() const { return camera_; }
  float scene_size() const { return scene_size_; }

  void reset() { camera_ = home_; }
  void set(const CameraView& camera);  // keeps the up vector of `home`
  void set_fov(float degrees);          // clamped to [1, 170]

  // Translates eye and target: `amount` = (right, world up, forward) in scene
  // sizes.
  void move(glm::vec3 amount);
  // Pans in the image plane (right, camera up), in scene sizes.
  void pan(float right, float up);
  // Turns the view around the eye (first person): yaw about the up vector,
  // pitch about the camera's right axis. Degrees; positive = left / up.
  void look(float yaw_degrees, float pitch_degrees);
  // Moves the eye around the target at a fixed distance. Degrees; positive =
  // the eye goes right / up.
  void orbit(float yaw_degrees, float pitch_degrees);
  // Scales the eye's distance to the target (< 1 comes closer).
  void dolly(float factor);

 private:
  // Pitch that keeps `direction` at least a degree away from the up axis,
  // where the view basis would be undefined.
  float limit_pitch(glm::vec3 direction, float pitch_degrees) const;

  CameraView home_, camera_;
  float scene_size_;
};

}  // namespace dtracer
