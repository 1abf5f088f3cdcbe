// What a ray hit, in the terms shading needs: point, normals turned to the
// side the ray came from, and a scale for offsetting new rays off it.
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/scene/scene.h"

namespace dtracer {

struct SurfaceHit {
  glm::vec3 point;
  glm::vec3 geometric_normal;  // unit, (v1-v0)x(v2-v0) direction, unflipped
  glm::vec3 side;              // geometric normal turned to the incoming ray: offset along it
  glm::vec3 normal;            // unit shading normal on the side of the incoming ray
  float offset;                // distance that clears the point's rounding error
  bool front_side;             // the ray arrived against the geometric normal
  uint32_t face;
  float u, v;  // barycentrics of vertices 1 and 2
};

// A new ray leaves `point` from `side` (a unit normal) without hitting the
// surface it starts on. The point is rebuilt from barycentrics, so its error
// is a few ULPs of the triangle's largest coordinate, whatever the scene
// scale; offsetting by a fixed multiple of that magnitude is scale-free
// (scaling the scene by 2^k gives bit-identical images).
inline constexpr float kRelativeOffset = 0x1p-18f;  // 64 ULPs of float

inline glm::vec3 offset_origin(const SurfaceHit& hit, const glm::vec3& side) {
  return hit.point + side * hit.offset;
}

inline float max_abs_component(const glm::vec3& v) {
  return std::max({std::fabs(v.x), std::fabs(v.y), std::fabs(v.z)});
}

// A shadow ray spans origin to light (or light sample), so t = 1 is the light
// itself: it stops just short of it, whatever the distance.
inline constexpr float kShadowRayEnd = 1.0f - 0x1p-20f;

inline bool is_black(const glm::vec3& c) {
  return c.x <= 0.0f && c.y <= 0.0f && c.z <= 0.0f;
}

// The hit of a ray travelling along `ray_direction` on `face` at barycentrics
// (u, v): one lane of make_surface_hits (surface_simd.h), the kernel's.
class FaceTable;
SurfaceHit make_surface_hit(const FaceTable& faces, uint32_t face, float u, float v,
                            const glm::vec3& ray_direction);

}  // namespace dtracer
