#include "core/sampling/warps.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace dtracer {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kInvPi = std::numbers::inv_pi_v<float>;
constexpr float kInv2Pi = 0.5f * std::numbers::inv_pi_v<float>;

// The largest float below 1: keeps u = 1 (a caller's rounding) inside [0, 1).
constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;

}  // namespace

glm::vec2 sample_concentric_disk(glm::vec2 u) {
  const glm::vec2 p = 2.0f * u - 1.0f;
  if (p.x == 0.0f && p.y == 0.0f) return {0.0f, 0.0f};
  float r, phi;
  if (std::abs(p.x) > std::abs(p.y)) {
    r = p.x;
    phi = 0.25f * kPi * (p.y / p.x);
  } else {
    r = p.y;
    phi = 0.5f * kPi - 0.25f * kPi * (p.x / p.y);
  }
  return {r * std::cos(phi), r * std::sin(phi)};
}

glm::vec3 sample_cosine_hemisphere(glm::vec2 u) {
  const glm::vec2 d = sample_concentric_disk(u);
  return {d.x, d.y, std::sqrt(std::max(0.0f, 1.0f - d.x * d.x - d.y * d.y))};
}

float cosine_hemisphere_pdf(float cos_theta) {
  return cos_theta > 0.0f ? cos_theta * kInvPi : 0.0f;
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
  if (!(one_minus_cos < 1.0f)) return 0.0f;  // cos <= 0 (or NaN): outside the lobe
  if (n == 0.0f) return 1.0f;                // also avoids 0 * log(0) = NaN
  // exp(n log(cos)) with log(cos) = log1p(-(1 - cos)): no digit of 1 - cos is lost.
  return std::exp(n * std::log1p(-std::max(one_minus_cos, 0.0f)));
}

glm::vec3 sample_phong_lobe(glm::vec2 u, float n) {
  n = std::max(n, 0.0f);
  // Inverting the cdf cos^(n+1) with 1 - u: cos = (1 - u)^(1/(n+1)). In the
  // 1 - cos form, log1p and expm1 keep full relative precision however narrow
  // the lobe; u = 0 gives the axis (pdf > 0), never the horizon (pdf = 0).
  const float log_cos = std::log1p(-std::min(u.x, kOneMinusEpsilon)) / (n + 1.0f);
  const float one_minus_cos = -std::expm1(log_cos);
  // sin from (1 - cos)(1 + cos), not sqrt(1 - cos^2): exact to float precision
  // at 1e-3 rad, and x^2 + y^2 + z^2 = 1 holds up to rounding.
  const float sin_alpha = std::sqrt(one_minus_cos * (2.0f - one_minus_cos));
  const float phi = 2.0f * kPi * u.y;
  return {sin_alpha * std::cos(phi), sin_alpha * std::sin(phi), 1.0f - one_minus_cos};
}

float phong_lobe_pdf_1mcos(float one_minus_cos_alpha, float n) {
  n = std::max(n, 0.0f);
  return (n + 1.0f) * kInv2Pi * cos_power(one_minus_cos_alpha, n);
}

float phong_lobe_pdf(float cos_alpha, float n) {
  return phong_lobe_pdf_1mcos(1.0f - cos_alpha, n);
}

glm::vec3 sample_uniform_triangle(glm::vec2 u) {
  float b0, b1;
  if (u.x < u.y) {
    b0 = 0.5f * u.x;
    b1 = u.y - b0;
  } else {
    b1 = 0.5f * u.y;
    b0 = u.x - b1;
  }
  // b0 + b1 is u.y or u.x (< 1) up to rounding; clamp so b2 is never negative.
  return {b0, b1, std::max(0.0f, 1.0f - b0 - b1)};
}

float power_heuristic(float own, float other) {
  if (std::isinf(own)) return 1.0f;
  if (!(own > 0.0f)) return 0.0f;
  // As a ratio, so no square overflows: an infinite `other` gives 0.
  const float ratio = other / own;
  return 1.0f / (1.0f + ratio * ratio);
}

}  // namespace dtracer
