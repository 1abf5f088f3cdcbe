#include "core/render/area_lights.h"

#include <cmath>
#include <glm/geometric.hpp>
#include <numbers>

#include "core/render/area_lights_simd.h"
#include "core/render/surface.h"

namespace dtracer {

AreaLights::AreaLights(const Scene& scene) {
  if (scene.area_lights.empty()) return;
  emitter_of_face_.assign(scene.faces.size(), -1);
  face_radiance_.assign(scene.faces.size(), glm::vec3(0.0f));
  std::vector<std::vector<float>> face_areas;
  for (const AreaLight& light : scene.area_lights) {
    std::vector<float>& areas = face_areas.emplace_back();
    float area = 0.0f;
    for (uint32_t face : light.faces) {
      areas.push_back(triangle_area(scene, face));
      area += areas.back();
    }
    // L_e = P c / (pi A), c the diffuse colour of each face's material.
    const float scale = light.power / (std::numbers::pi_v<float> * area);
    glm::vec3 flux(0.0f), centroid(0.0f);
    first_slot_.push_back(static_cast<int32_t>(slots_.size() / kSlotFloats));
    for (size_t k = 0; k < light.faces.size(); ++k) {
      const uint32_t face = light.faces[k];
      const glm::uvec3 f = scene.faces[face];
      const glm::vec3 a = scene.vertices[f.x], b = scene.vertices[f.y], c = scene.vertices[f.z];
      centroid += (a + b + c) * (areas[k] / (3.0f * area));
      emitter_of_face_[face] = static_cast<int32_t>(lights_.size());
      const glm::vec3& colour = scene.materials[scene.face_materials[face]].diffuse;
      face_radiance_[face] = colour * scale;
      flux += colour * (light.power * areas[k] / area);
      const glm::vec3& normal = scene.face_normals[face];
      const float offset = kRelativeOffset * std::max({max_abs_component(a), max_abs_component(b),
                                                       max_abs_component(c)});
      for (const glm::vec3& v : {a, b, c, normal, face_radiance_[face]}) {
        slots_.insert(slots_.end(), {v.x, v.y, v.z});
      }
      slots_.push_back(offset);
    }
    lights_.push_back({flux, centroid});
    area_.push_back(area);
  }
  by_area_ = DiscreteCdf(face_areas);
}

LightPoint AreaLights::sample(uint32_t light, glm::vec2 u) const {
  const LightPointsLanes p =
      sample_area_lights(tables(), simd::hn::Set(simd::DI(), static_cast<int32_t>(light)),
                         simd::splat(u.x), simd::splat(u.y));
  return {simd::lane(p.point, 0), simd::lane(p.normal, 0), simd::lane(p.radiance, 0),
          simd::lane(p.offset, 0)};
}

float shadow_ray_end(const glm::vec3& to_light, const LightPoint& point, float cos_light) {
  using namespace simd;
  const Floats distance = sqrt(splat(glm::dot(to_light, to_light)));
  return lane(shadow_ray_end(distance, splat(point.offset), splat(cos_light)), 0);
}

}  // namespace dtracer
