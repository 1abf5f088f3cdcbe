// Small scenes built in code, for kernel tests that must not depend on the
// loader: every number in them is known.
#pragma once

#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>

#include "core/scene/scene.h"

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

namespace dtracer::test {

// Icosphere of radius `radius` around `centre`, `subdivisions` times split
// (20 * 4^s flat triangles), wound outward or inward.
inline void add_icosphere(Scene& scene, glm::vec3 centre, float radius, int subdivisions,
                          bool inward, uint32_t material) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<glm::vec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                              {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                              {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<glm::uvec3> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                               {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                               {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                               {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p = glm::normalize(p);
  for (int s = 0; s < subdivisions; ++s) {
    std::vector<glm::uvec3> next;
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoints;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      v.push_back(glm::normalize(v[a] + v[b]));
      return midpoints[key] = static_cast<uint32_t>(v.size() - 1);
    };
    for (const auto& tri : f) {
      const uint32_t ab = midpoint(tri.x, tri.y), bc = midpoint(tri.y, tri.z),
                     ca = midpoint(tri.z, tri.x);
      next.insert(next.end(), {{tri.x, ab, ca}, {tri.y, bc, ab}, {tri.z, ca, bc}, {ab, bc, ca}});
    }
    f = std::move(next);
  }
  for (const auto& tri : f) {
    const glm::vec3 a = centre + radius * v[tri.x], b = centre + radius * v[tri.y],
                    c = centre + radius * v[tri.z];
    if (inward) add_triangle(scene, a, c, b, material);
    else add_triangle(scene, a, b, c, material);
  }
}

}  // namespace dtracer::test
