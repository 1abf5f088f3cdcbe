// Area lights as the path tracer sees them: which faces emit what, and how
// to pick a uniform point on a light (triangle by area, then uniform in it).
// The path tracer picks a packet's points at once, each lane on its own light
// (area_lights_simd.h, the one implementation: sample() here runs it on one
// lane).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

#include "core/sampling/discrete_cdf.h"
#include "core/scene/scene.h"

namespace dtracer {

struct LightPoint {
  glm::vec3 point;
  glm::vec3 normal;    // front (emitting) side: the geometric normal
  glm::vec3 radiance;  // L_e
  float offset;        // rounding scale of the point, for ending shadow rays short of it
};

// Where a shadow ray to `point` must end (one lane of the kernel's
// shadow_ray_end, area_lights_simd.h).
float shadow_ray_end(const glm::vec3& to_light, const LightPoint& point, float cos_light);

class AreaLights {
 public:
  explicit AreaLights(const Scene& scene);

  size_t count() const { return lights_.size(); }
  // L_e of a face seen from its front side; zero for faces that do not emit.
  glm::vec3 emitted(uint32_t face) const {
    return emitter_of_face_.empty() || emitter_of_face_[face] < 0 ? glm::vec3(0.0f)
                                                                  : face_radiance_[face];
  }
  bool emits(uint32_t face) const {
    return !emitter_of_face_.empty() && emitter_of_face_[face] >= 0;
  }
  // The light a face belongs to; only for faces that emit.
  uint32_t light_of(uint32_t face) const { return static_cast<uint32_t>(emitter_of_face_[face]); }
  // A uniform point on light `light`; its area density is 1 / area(light).
  // u.x picks the triangle by area and, rescaled, places the point with u.y,
  // so a stratified u gives points stratified over the whole light.
  LightPoint sample(uint32_t light, glm::vec2 u) const;
  float area(uint32_t light) const { return area_[light]; }
  // Total emitted power per channel: P times the area-weighted colour of its faces.
  glm::vec3 flux(uint32_t light) const { return lights_[light].flux; }
  // The area-weighted centre of its faces.
  glm::vec3 centroid(uint32_t light) const { return lights_[light].centroid; }

  // What the packet-wide sampler reads. Every light's faces sit in one list
  // of slots, light l's from first_slot[l] in the order of its CDF (the
  // table's distribution l), each slot kSlotFloats floats: the triangle's
  // corners a, b, c, its normal, its L_e and its rounding scale. A hit's
  // emitter is gathered by face: its light (-1 none) and its L_e (three
  // floats a face); both null without area lights.
  static constexpr int32_t kSlotFloats = 16;
  struct Tables {
    DiscreteCdf::Table by_area;
    const int32_t* first_slot;
    const float* area;
    const float* slots;
    const int32_t* light_of_face;
    const float* face_radiance;
  };
  Tables tables() const {
    if (emitter_of_face_.empty())
      return {by_area_.table(), nullptr, nullptr, nullptr, nullptr, nullptr};
    return {by_area_.table(), first_slot_.data(),      area_.data(),
            slots_.data(),    emitter_of_face_.data(), &face_radiance_[0].x};
  }

 private:
  struct Light {
    glm::vec3 flux;
    glm::vec3 centroid;
  };
  std::vector<Light> lights_;
  DiscreteCdf by_area_;  // distribution l: light l's faces by area
  std::vector<int32_t> first_slot_;
  std::vector<float> area_, slots_;
  std::vector<int32_t> emitter_of_face_;  // light index per face, -1 none; empty: no area lights
  std::vector<glm::vec3> face_radiance_;
};

}  // namespace dtracer
