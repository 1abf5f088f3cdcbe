// An orthonormal basis around a unit vector, for moving sampled directions
// between local coordinates (z = the given axis) and scene space.
#pragma once

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace dtracer {

struct OrthonormalBasis {
  glm::vec3 s, t, n;  // right-handed: s x t = n

  // Duff et al. 2017, "Building an Orthonormal Basis, Revisited": branchless
  // and continuous except across z = 0, with no precision loss near n = -z
  // (Frisvad's 2012 version breaks down there). `normal` must be unit length.
  explicit OrthonormalBasis(const glm::vec3& normal) : n(normal) {
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float b = n.x * n.y * a;
    s = glm::vec3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
    t = glm::vec3(b, sign + n.y * n.y * a, -n.y);
  }

  glm::vec3 to_local(const glm::vec3& v) const {
    return {glm::dot(v, s), glm::dot(v, t), glm::dot(v, n)};
  }
  glm::vec3 to_world(const glm::vec3& v) const { return s * v.x + t * v.y + n * v.z; }
};

}  // namespace dtracer
