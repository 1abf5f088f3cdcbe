#include "core/sampling/warps.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/sampling/orthonormal_basis.h"
#include "core/sampling/warps_simd.h"

namespace dtracer {
namespace {

using warp_constants::kInv2Pi;
using warp_constants::kOneMinusEpsilon;
using warp_constants::kPi;

}  // namespace

glm::vec2 sample_concentric_disk(glm::vec2 u) {
  simd::Floats x, y;
  sample_concentric_disk(simd::splat(u.x), simd::splat(u.y), x, y);
  return {simd::lane(x, 0), simd::lane(y, 0)};
}

glm::vec3 sample_cosine_hemisphere(glm::vec2 u) {
  return simd::lane(sample_cosine_hemisphere(simd::splat(u.x), simd::splat(u.y)), 0);
}

float cosine_hemisphere_pdf(float cos_theta) {
  return simd::lane(cosine_hemisphere_pdf(simd::splat(cos_theta)), 0);
}

glm::vec3 sample_uniform_hemisphere(glm::vec2 u) {
  const float one_minus_z = std::min(u.x, kOneMinusEpsilon);  // z in (0, 1]
  const float r = std::sqrt(one_minus_z * (2.0f - one_minus_z));
  const float phi = 2.0f * kPi * u.y;
  return {r * std::cos(phi), r * std::sin(phi), 1.0f - one_minus_z};
}

float uniform_hemisphere_pdf(float cos_theta) {
  return cos_theta > 0.0f ? kInv2Pi : 0.0f;
}

float local_one_minus_cos(const glm::vec3& d) {
  // 1 - z = (1 - z^2) / (1 + z) = (x^2 + y^2) / (1 + z) for a unit d.
  return d.z > 0.0f ? (d.x * d.x + d.y * d.y) / (1.0f + d.z) : 1.0f - d.z;
}

float cos_power(float one_minus_cos, float n) {
  return simd::lane(cos_power(simd::splat(one_minus_cos), simd::splat(n)), 0);
}

glm::vec3 sample_phong_lobe(glm::vec2 u, float n) {
  return simd::lane(sample_phong_lobe(simd::splat(u.x), simd::splat(u.y), simd::splat(n)), 0);
}

float phong_lobe_pdf_1mcos(float one_minus_cos_alpha, float n) {
  return simd::lane(phong_lobe_pdf_1mcos(simd::splat(one_minus_cos_alpha), simd::splat(n)), 0);
}

float phong_lobe_pdf(float cos_alpha, float n) {
  return phong_lobe_pdf_1mcos(1.0f - cos_alpha, n);
}

glm::vec3 sample_uniform_triangle(glm::vec2 u) {
  return simd::lane(sample_uniform_triangle(simd::splat(u.x), simd::splat(u.y)), 0);
}

float power_heuristic(float own, float other) {
  return simd::lane(power_heuristic(simd::splat(own), simd::splat(other)), 0);
}

// One lane of the packet-wide basis (warps_simd.h).
OrthonormalBasis::OrthonormalBasis(const glm::vec3& normal) {
  const OrthonormalBasisLanes basis(simd::splat(normal));
  s = simd::lane(basis.s, 0);
  t = simd::lane(basis.t, 0);
  n = simd::lane(basis.n, 0);
}

}  // namespace dtracer
