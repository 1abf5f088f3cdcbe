// Which light a shadow ray goes to. The thesis sends one shadow ray to every
// light at every hit: right for a few lights, but its cost grows with their
// number. Past kSampleEveryLightUpTo lights one light is picked per hit, with
// a probability that follows what each light would bring to that point if
// nothing were in the way (power x cosine / distance^2 for a point light,
// power / distance^2 for an area light, the distance kept above the light's
// own size), mixed with a share by power alone so that every light that can
// contribute keeps a probability well above zero; its contribution is
// divided by that probability. An area light the path's own ray hits is
// weighed against the same probability, recomputed at the point the ray
// left (multiple importance sampling). Measured in docs/accuracy.md
// ("Many lights"); a scene with a few lights is not affected at all.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

#include "core/render/area_lights.h"
#include "core/scene/scene.h"

namespace dtracer {

class LightSelection {
 public:
  static constexpr uint32_t kSampleEveryLightUpTo = 4;
  static constexpr float kPowerShare = 0.2f;

  // Lights are numbered area lights first (as AreaLights numbers them), then
  // the scene's point lights.
  LightSelection(const Scene& scene, const AreaLights& area_lights);

  bool samples_every_light() const { return lights_.empty(); }
  uint32_t area_light_count() const { return area_count_; }

  struct Pick {
    uint32_t light;
    float probability;
    float remapped_u;  // u rescaled within the light's interval: uniform in [0, 1) again
  };
  // One light for a hit at `point` whose shading normal is `normal`.
  Pick pick(const glm::vec3& point, const glm::vec3& normal, float u) const;
  // The probability that pick(point, normal, .) returns `light`; 1 when every
  // light gets a shadow ray.
  float probability(const glm::vec3& point, const glm::vec3& normal, uint32_t light) const;

 private:
  struct Light {
    glm::vec3 position;  // a point light's, an area light's centroid
    float power;         // brightest channel
    float power_share;   // power / total power
    float size2;         // squared distance below which an area light is not a point
    bool is_point;
  };
  // What the light would bring to the point, up to a common factor.
  float estimate(const Light& light, const glm::vec3& point, const glm::vec3& normal) const;
  float total_estimate(const glm::vec3& point, const glm::vec3& normal) const;
  struct Mix {
    float estimate_scale;  // (1 - kPowerShare) / total estimate, 0 if the estimates fail
    float power_share;     // kPowerShare, or 1 if the estimates fail
  };
  Mix mix(const glm::vec3& point, const glm::vec3& normal) const;
  float weight(const Light& light, const glm::vec3& point, const glm::vec3& normal,
               const Mix& mix) const;

  uint32_t area_count_ = 0;
  std::vector<Light> lights_;  // empty: every light gets a shadow ray
};

}  // namespace dtracer
