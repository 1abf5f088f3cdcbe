#include "core/render/phong.h"

#include <algorithm>
#include <glm/geometric.hpp>
#include <numbers>

#include "core/sampling/orthonormal_basis.h"
#include "core/sampling/warps.h"

namespace dtracer {
namespace {

constexpr float kInvPi = std::numbers::inv_pi_v<float>;
constexpr float kInv2Pi = 0.5f * std::numbers::inv_pi_v<float>;

float max_channel(const glm::vec3& v) {
  return std::max({v.x, v.y, v.z, 0.0f});
}

}  // namespace

float phong_one_minus_cos_alpha(const glm::vec3& normal, const glm::vec3& wi, const glm::vec3& wo) {
  // 1 - cos(alpha) = |wi - mirror(wo)|^2 / 2, the chord, which keeps its
  // digits at tiny alpha where a float dot product rounds to 1. And
  // wi - mirror(wo) = tangential(wi + wo) + (n.wi - n.wo) n: both parts are
  // symmetric in wi and wo, so f_r(wi, wo) == f_r(wo, wi) bit for bit.
  const glm::vec3 sum = wi + wo;
  const glm::vec3 tangential = sum - glm::dot(normal, sum) * normal;
  const float along = glm::dot(normal, wi) - glm::dot(normal, wo);
  return 0.5f * (glm::dot(tangential, tangential) + along * along);
}

PhongLobes phong_lobes(const PhongParams& p, const glm::vec3& normal, const glm::vec3& wi,
                       const glm::vec3& wo) {
  PhongLobes out;
  const float cos_i = glm::dot(normal, wi);
  if (!(cos_i > 0.0f) || !(glm::dot(normal, wo) > 0.0f)) return out;
  out.diffuse = p.kd * kInvPi;
  out.diffuse_pdf = cosine_hemisphere_pdf(cos_i);
  // A purely diffuse material (most of them) skips the lobe's log/exp.
  if (p.ks.x <= 0.0f && p.ks.y <= 0.0f && p.ks.z <= 0.0f) return out;
  const float n = std::max(p.exponent, 0.0f);
  const float cos_n = cos_power(phong_one_minus_cos_alpha(normal, wi, wo), n);
  out.glossy = p.ks * ((n + 2.0f) * kInv2Pi * cos_n);
  out.glossy_pdf = (n + 1.0f) * kInv2Pi * cos_n;
  return out;
}

glm::vec3 phong_eval(const PhongParams& p, const glm::vec3& normal, const glm::vec3& wi,
                     const glm::vec3& wo) {
  const PhongLobes lobes = phong_lobes(p, normal, wi, wo);
  return lobes.diffuse + lobes.glossy;
}

glm::vec3 mirror_direction(const glm::vec3& normal, const glm::vec3& wo) {
  return glm::normalize(2.0f * glm::dot(normal, wo) * normal - wo);
}

glm::vec3 sample_phong_diffuse(const glm::vec3& normal, glm::vec2 u) {
  return OrthonormalBasis(normal).to_world(sample_cosine_hemisphere(u));
}

float phong_diffuse_pdf(const glm::vec3& normal, const glm::vec3& wi) {
  return cosine_hemisphere_pdf(glm::dot(normal, wi));
}

glm::vec3 sample_phong_glossy(float exponent, const glm::vec3& normal, const glm::vec3& wo,
                              glm::vec2 u) {
  return OrthonormalBasis(mirror_direction(normal, wo)).to_world(sample_phong_lobe(u, exponent));
}

float phong_glossy_pdf(float exponent, const glm::vec3& normal, const glm::vec3& wi,
                       const glm::vec3& wo) {
  return phong_lobe_pdf_1mcos(phong_one_minus_cos_alpha(normal, wi, wo), exponent);
}

float phong_glossy_weight(float exponent, float cos_theta_i) {
  const float n = std::max(exponent, 0.0f);
  return cos_theta_i > 0.0f ? (n + 2.0f) / (n + 1.0f) * cos_theta_i : 0.0f;
}

EventWeights phong_event_weights(const PhongParams& p, float reflection, float refraction) {
  const float phong = std::max(0.0f, 1.0f - reflection - refraction);
  return {phong * p.kd, phong * p.ks, glm::vec3(reflection), glm::vec3(refraction)};
}

EventProbabilities event_probabilities(const EventWeights& weights) {
  // Max channel, not luminance. The estimator divides by P_e, so any choice
  // is unbiased; max channel has the lower variance: weights[e] / P_e <= 1 in
  // every channel, so the roulette never amplifies a path's throughput, and
  // the brightest channel survives exactly as often as its energy says. By
  // luminance, kd = (0.9, 0.05, 0.05) gets P = 0.23 and multiplies red by 3.9
  // per bounce: fireflies. Grey materials get the same P either way. (When
  // the maxima sum past 1 they are normalized: the factor stays <= that sum.)
  EventProbabilities p{};
  float total = 0.0f;
  for (size_t e = 0; e < kScatterEvents; ++e) total += p[e] = max_channel(weights[e]);
  if (total > 1.0f) {
    for (size_t e = 0; e < kScatterEvents; ++e) p[e] /= total;
  } else {
    p[kScatterEvents] = 1.0f - total;
  }
  return p;
}

float scattering_albedo(const EventWeights& weights) {
  float total = 0.0f;
  for (const glm::vec3& w : weights) total += max_channel(w);
  return total;
}

EventProbabilities scattering_probabilities(const EventWeights& weights, float survival) {
  EventProbabilities p{};
  const float total = scattering_albedo(weights);
  if (!(total > 0.0f) || !(survival > 0.0f)) {
    p[kScatterEvents] = 1.0f;
    return p;
  }
  survival = std::min(survival, 1.0f);
  for (size_t e = 0; e < kScatterEvents; ++e) p[e] = max_channel(weights[e]) / total * survival;
  p[kScatterEvents] = 1.0f - survival;
  return p;
}

namespace {

// u's place within [start, start + width), rescaled to [0, 1).
float remap(float u, float start, float width) {
  return std::clamp((u - start) / width, 0.0f, 0x1.fffffep-1f);
}

}  // namespace

EventChoice choose_event(const EventProbabilities& p, float u) {
  float cumulative = 0.0f;
  size_t last = kScatterEvents;
  for (size_t e = 0; e < kScatterEvents; ++e) {
    if (p[e] <= 0.0f) continue;
    last = e;
    cumulative += p[e];
    if (u < cumulative) return {static_cast<Event>(e), p[e], remap(u, cumulative - p[e], p[e])};
  }
  // Without absorption a u past the rounded sum still belongs to the last event.
  if (p[kScatterEvents] > 0.0f || last == kScatterEvents) {
    const float absorbed = std::max(p[kScatterEvents], 1.0f - cumulative);
    return {Event::kAbsorbed, absorbed, remap(u, cumulative, absorbed)};
  }
  return {static_cast<Event>(last), p[last], remap(u, cumulative - p[last], p[last])};
}

}  // namespace dtracer
