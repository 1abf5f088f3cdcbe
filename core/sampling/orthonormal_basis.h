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
  // One lane of OrthonormalBasisLanes (warps_simd.h), the kernel's basis.
  explicit OrthonormalBasis(const glm::vec3& normal);

  glm::vec3 to_local(const glm::vec3& v) const {
    return {glm::dot(v, s), glm::dot(v, t), glm::dot(v, n)};
  }
  glm::vec3 to_world(const glm::vec3& v) const { return s * v.x + t * v.y + n * v.z; }
};

}  // namespace dtracer
