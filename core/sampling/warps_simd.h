// The warps of warps.h for a packet's lanes at once: the one implementation (the
// scalar functions of warps.h run it on one lane). Only for translation
// units built for the kernel's target (core/sampling, core/render).
#pragma once

#include <hwy/contrib/math/math-inl.h>

#include <numbers>

#include "core/sampling/simd.h"

namespace dtracer {

namespace warp_constants {
inline constexpr float kPi = std::numbers::pi_v<float>;
inline constexpr float kInvPi = std::numbers::inv_pi_v<float>;
inline constexpr float kInv2Pi = 0.5f * std::numbers::inv_pi_v<float>;
// The largest float below 1: keeps u = 1 (a caller's rounding) inside [0, 1).
inline constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;
}  // namespace warp_constants

// Shirley-Chiu concentric map onto the unit disk, in polar form: the point
// is r (cos phi, sin phi), or the centre. The warps are split around their
// sine and cosine so that a packet drawing two kinds of direction takes one
// of each for both (sample_phong_diffuse_or_glossy, phong_simd.h).
struct DiskPolarLanes {
  simd::Floats r, phi;
  simd::Mask centre;
};

inline DiskPolarLanes concentric_disk_polar(simd::Floats ux, simd::Floats uy) {
  using namespace simd;
  using warp_constants::kPi;
  const Floats px = splat(2.0f) * ux - splat(1.0f), py = splat(2.0f) * uy - splat(1.0f);
  const Mask wide = hn::Gt(abs(px), abs(py));
  return {select(wide, px, py),
          select(wide, splat(0.25f * kPi) * (py / px),
                 splat(0.5f * kPi) - splat(0.25f * kPi) * (px / py)),
          hn::And(hn::Eq(px, zero()), hn::Eq(py, zero()))};
}

inline void concentric_disk_point(const DiskPolarLanes& p, simd::Floats cos_phi,
                                  simd::Floats sin_phi, simd::Floats& x, simd::Floats& y) {
  using namespace simd;
  x = select(p.centre, zero(), p.r * cos_phi);
  y = select(p.centre, zero(), p.r * sin_phi);
}

inline void sample_concentric_disk(simd::Floats ux, simd::Floats uy, simd::Floats& x,
                                   simd::Floats& y) {
  using namespace simd;
  const DiskPolarLanes p = concentric_disk_polar(ux, uy);
  concentric_disk_point(p, hn::Cos(DF(), p.phi), hn::Sin(DF(), p.phi), x, y);
}

// Malley's method: the disk point lifted onto the hemisphere.
inline simd::V3 cosine_hemisphere_above(simd::Floats x, simd::Floats y) {
  using namespace simd;
  return {x, y, sqrt(max(zero(), splat(1.0f) - x * x - y * y))};
}

inline simd::V3 sample_cosine_hemisphere(simd::Floats ux, simd::Floats uy) {
  simd::Floats x, y;
  sample_concentric_disk(ux, uy, x, y);
  return cosine_hemisphere_above(x, y);
}

inline simd::Floats cosine_hemisphere_pdf(simd::Floats cos_theta) {
  using namespace simd;
  return select_zero(hn::Gt(cos_theta, zero()), cos_theta * splat(warp_constants::kInvPi));
}

// cos(alpha)^n = exp(n log1p(-(1 - cos))); 0 outside the lobe (and for NaN), 1 at n = 0.
inline simd::Floats cos_power(simd::Floats one_minus_cos, simd::Floats n) {
  using namespace simd;
  const Mask inside = hn::Lt(one_minus_cos, splat(1.0f));
  const Floats power = hn::Exp(DF(), n * hn::Log1p(DF(), -max(one_minus_cos, zero())));
  return select_zero(inside, select(hn::Eq(n, zero()), splat(1.0f), power));
}

// The Phong lobe about +z, pdf (n+1)/(2 pi) cos^n(alpha), in the 1 - cos
// form; in polar form, the direction is (sin_alpha (cos phi, sin phi), cos_alpha).
struct LobePolarLanes {
  simd::Floats sin_alpha, phi, cos_alpha;
};

inline LobePolarLanes phong_lobe_polar(simd::Floats ux, simd::Floats uy, simd::Floats n) {
  using namespace simd;
  using namespace warp_constants;
  n = max(n, zero());
  const Floats log_cos = hn::Log1p(DF(), -min(ux, splat(kOneMinusEpsilon))) / (n + splat(1.0f));
  const Floats one_minus_cos = -hn::Expm1(DF(), log_cos);
  return {sqrt(one_minus_cos * (splat(2.0f) - one_minus_cos)), splat(2.0f * kPi) * uy,
          splat(1.0f) - one_minus_cos};
}

inline simd::V3 phong_lobe_direction(const LobePolarLanes& p, simd::Floats cos_phi,
                                     simd::Floats sin_phi) {
  return {p.sin_alpha * cos_phi, p.sin_alpha * sin_phi, p.cos_alpha};
}

inline simd::V3 sample_phong_lobe(simd::Floats ux, simd::Floats uy, simd::Floats n) {
  using namespace simd;
  const LobePolarLanes p = phong_lobe_polar(ux, uy, n);
  return phong_lobe_direction(p, hn::Cos(DF(), p.phi), hn::Sin(DF(), p.phi));
}

inline simd::Floats phong_lobe_pdf_1mcos(simd::Floats one_minus_cos_alpha, simd::Floats n) {
  using namespace simd;
  n = max(n, zero());
  return (n + splat(1.0f)) * splat(warp_constants::kInv2Pi) * cos_power(one_minus_cos_alpha, n);
}

// Heitz's uniform triangle map: barycentrics (b0, b1, b2), b2 clamped at 0
// against the rounding of 1 - b0 - b1.
inline simd::V3 sample_uniform_triangle(simd::Floats ux, simd::Floats uy) {
  using namespace simd;
  const Mask below = hn::Lt(ux, uy);
  const Floats half_x = splat(0.5f) * ux, half_y = splat(0.5f) * uy;
  const Floats b0 = select(below, half_x, ux - half_y);
  const Floats b1 = select(below, uy - half_x, half_y);
  return {b0, b1, max(zero(), splat(1.0f) - b0 - b1)};
}

// Veach's power heuristic: 1 for an infinite `own`, 0 for own <= 0 or NaN.
inline simd::Floats power_heuristic(simd::Floats own, simd::Floats other) {
  using namespace simd;
  const Floats ratio = other / own;
  const Floats w = splat(1.0f) / (splat(1.0f) + ratio * ratio);
  const Mask infinite = hn::Eq(own, splat(std::numeric_limits<float>::infinity()));
  return select(infinite, splat(1.0f), select_zero(hn::Gt(own, zero()), w));
}

// OrthonormalBasis (orthonormal_basis.h) around a packet's unit normals: local to world.
struct OrthonormalBasisLanes {
  simd::V3 s, t, n;
  explicit OrthonormalBasisLanes(const simd::V3& normal) : n(normal) {
    using namespace simd;
    const Floats sign = hn::CopySign(splat(1.0f), n.z);
    const Floats a = splat(-1.0f) / (sign + n.z);
    const Floats b = n.x * n.y * a;
    s = {splat(1.0f) + sign * n.x * n.x * a, sign * b, -sign * n.x};
    t = {b, sign + n.y * n.y * a, -n.y};
  }
  simd::V3 to_world(const simd::V3& v) const { return s * v.x + t * v.y + n * v.z; }
};

}  // namespace dtracer
