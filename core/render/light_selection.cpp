#include "core/render/light_selection.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <numbers>

namespace dtracer {
namespace {

float max_channel(const glm::vec3& v) {
  return std::max({v.x, v.y, v.z, 0.0f});
}

constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;

}  // namespace

LightSelection::LightSelection(const Scene& scene, const AreaLights& area_lights)
    : area_count_(static_cast<uint32_t>(area_lights.count())) {
  const size_t count = area_lights.count() + scene.lights.size();
  if (count <= kSampleEveryLightUpTo) return;
  lights_.reserve(count);
  for (uint32_t light = 0; light < area_count_; ++light) {
    // An area light emits P c (c its faces' colour) from its area A: closer
    // than about sqrt(A) it is not a point any more.
    lights_.push_back({area_lights.centroid(light), max_channel(area_lights.flux(light)), 0.0f,
                       area_lights.area(light), false});
  }
  for (const PointLight& light : scene.lights) {
    lights_.push_back({light.position,
                       4.0f * std::numbers::pi_v<float> * max_channel(light.intensity), 0.0f, 0.0f,
                       true});
  }
  double total = 0.0;
  for (const Light& light : lights_) total += light.power;
  for (Light& light : lights_) {
    light.power_share = total > 0.0 ? static_cast<float>(light.power / total)
                                    : 1.0f / static_cast<float>(lights_.size());
  }
}

float LightSelection::estimate(const Light& light, const glm::vec3& point,
                               const glm::vec3& normal) const {
  const glm::vec3 to_light = light.position - point;
  const float distance2 = glm::dot(to_light, to_light);
  if (light.is_point) {
    // Below the surface a point light brings nothing: the shadow ray is not even traced.
    const float cosine = glm::dot(to_light, normal);
    if (!(cosine > 0.0f) || !(distance2 > 0.0f)) return 0.0f;
    return light.power * cosine / (distance2 * std::sqrt(distance2));
  }
  // Parts of an area light may be above the horizon while its centroid is
  // not: no cosine, which could only rule it out wrongly.
  return light.power / std::max(distance2, light.size2);
}

float LightSelection::total_estimate(const glm::vec3& point, const glm::vec3& normal) const {
  float total = 0.0f;
  for (const Light& light : lights_) total += estimate(light, point, normal);
  return total;
}

// probability(light) = (1 - s) estimate / total + s power_share, s = kPowerShare;
// all of it by power where the estimates say nothing (no light above the
// surface) or too much (a point standing on a point light).
LightSelection::Mix LightSelection::mix(const glm::vec3& point, const glm::vec3& normal) const {
  const float total = total_estimate(point, normal);
  if (!(total > 0.0f) || !std::isfinite(total)) return {0.0f, 1.0f};
  return {(1.0f - kPowerShare) / total, kPowerShare};
}

float LightSelection::weight(const Light& light, const glm::vec3& point, const glm::vec3& normal,
                             const Mix& mix) const {
  const float by_power = mix.power_share * light.power_share;
  return mix.estimate_scale > 0.0f ? mix.estimate_scale * estimate(light, point, normal) + by_power
                                   : by_power;
}

LightSelection::Pick LightSelection::pick(const glm::vec3& point, const glm::vec3& normal,
                                          float u) const {
  const Mix m = mix(point, normal);
  float start = 0.0f, last_p = 0.0f;
  uint32_t last = 0;
  for (uint32_t i = 0; i < lights_.size(); ++i) {
    const float p = weight(lights_[i], point, normal, m);
    if (!(p > 0.0f)) continue;
    if (u < start + p) return {i, p, std::min((u - start) / p, kOneMinusEpsilon)};
    start += p;
    last = i;
    last_p = p;
  }
  // u past the rounded sum belongs to the last light that can be picked.
  return {last, last_p, std::clamp((u - (start - last_p)) / last_p, 0.0f, kOneMinusEpsilon)};
}

float LightSelection::probability(const glm::vec3& point, const glm::vec3& normal,
                                  uint32_t light) const {
  if (lights_.empty()) return 1.0f;
  return weight(lights_[light], point, normal, mix(point, normal));
}

}  // namespace dtracer
