// Small scenes built in code, for kernel tests that must not depend on the
// loader: every number in them is known.
#pragma once

#include <glm/geometric.hpp>

#include "core/scene.h"

namespace dtracer::test {

inline uint32_t add_material(Scene& scene, const Material& material) {
  scene.materials.push_back(material);
  return static_cast<uint32_t>(scene.materials.size() - 1);
}

inline void add_triangle(Scene& scene, glm::vec3 a, glm::vec3 b, glm::vec3 c, uint32_t material) {
  const uint32_t base = static_cast<uint32_t>(scene.vertices.size());
  scene.vertices.insert(scene.vertices.end(), {a, b, c});
  scene.faces.push_back({base, base + 1, base + 2});
  scene.face_normals.push_back(glm::normalize(glm::cross(b - a, c - a)));
  scene.face_materials.push_back(material);
}

// Axis-aligned square in the plane z = height, centred on (cx, cy), facing +Z.
inline void add_floor(Scene& scene, float cx, float cy, float half, float height,
                      uint32_t material) {
  const glm::vec3 a{cx - half, cy - half, height}, b{cx + half, cy - half, height},
      c{cx + half, cy + half, height}, d{cx - half, cy + half, height};
  add_triangle(scene, a, b, c, material);
  add_triangle(scene, a, c, d, material);
}

inline Material diffuse_material(glm::vec3 kd) {
  Material m;
  m.name = "diffuse";
  m.diffuse = kd;
  return m;
}

}  // namespace dtracer::test
