#include "core/render/area_lights.h"

#include <cmath>
#include <glm/geometric.hpp>
#include <numbers>

#include "core/render/surface.h"
#include "core/sampling/warps.h"

namespace dtracer {
namespace {

DiscreteCdf face_cdf(const Scene& scene, const std::vector<uint32_t>& faces, float& total) {
  std::vector<float> areas;
  areas.reserve(faces.size());
  total = 0.0f;
  for (uint32_t face : faces) {
    areas.push_back(triangle_area(scene, face));
    total += areas.back();
  }
  return DiscreteCdf(areas);
}

}  // namespace

AreaLights::AreaLights(const Scene& scene) : scene_(scene) {
  if (scene.area_lights.empty()) return;
  emitter_of_face_.assign(scene.faces.size(), -1);
  face_radiance_.assign(scene.faces.size(), glm::vec3(0.0f));
  for (const AreaLight& light : scene.area_lights) {
    float area = 0.0f;
    DiscreteCdf cdf = face_cdf(scene, light.faces, area);
    // L_e = P c / (pi A), c the diffuse colour of each face's material.
    const float scale = light.power / (std::numbers::pi_v<float> * area);
    glm::vec3 flux(0.0f), centroid(0.0f);
    for (uint32_t face : light.faces) {
      const glm::uvec3 f = scene.faces[face];
      centroid += (scene.vertices[f.x] + scene.vertices[f.y] + scene.vertices[f.z]) *
                  (triangle_area(scene, face) / (3.0f * area));
      emitter_of_face_[face] = static_cast<int32_t>(lights_.size());
      const glm::vec3& colour = scene.materials[scene.face_materials[face]].diffuse;
      face_radiance_[face] = colour * scale;
      flux += colour * (light.power * triangle_area(scene, face) / area);
    }
    lights_.push_back({light.faces, std::move(cdf), area, flux, centroid});
  }
}

LightPoint AreaLights::sample(uint32_t light, glm::vec2 u) const {
  const Light& l = lights_[light];
  const DiscreteCdf::Sample pick = l.by_area.sample(u.x);
  const uint32_t face = l.faces[pick.index];
  const glm::vec2 u_point{pick.remapped_u, u.y};
  const glm::uvec3 f = scene_.faces[face];
  const glm::vec3 a = scene_.vertices[f.x], b = scene_.vertices[f.y], c = scene_.vertices[f.z];
  const glm::vec3 bary = sample_uniform_triangle(u_point);
  LightPoint out;
  out.point = a * bary.x + b * bary.y + c * bary.z;
  out.normal = scene_.face_normals[face];
  out.radiance = face_radiance_[face];
  out.offset = kRelativeOffset *
               std::max({max_abs_component(a), max_abs_component(b), max_abs_component(c)});
  return out;
}

}  // namespace dtracer
