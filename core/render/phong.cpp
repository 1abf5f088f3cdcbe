#include "core/render/phong.h"

#include <algorithm>
#include <glm/geometric.hpp>
#include <numbers>

#include "core/render/phong_simd.h"

namespace dtracer {
namespace {

// The scalar functions are the packet-wide ones (phong_simd.h) on one lane.
namespace hn = simd::hn;
simd::V3 splat(const glm::vec3& v) {
  return simd::splat(v);
}
simd::Floats splat(float v) {
  return simd::splat(v);
}
PhongParamsLanes splat(const PhongParams& p) {
  return {splat(p.kd), splat(p.ks), splat(p.exponent)};
}
EventWeightsLanes splat(const EventWeights& w) {
  EventWeightsLanes out;
  for (size_t e = 0; e < kScatterEvents; ++e) out.w[e] = splat(w[e]);
  return out;
}
EventProbabilities lane0(const EventProbabilitiesLanes& p) {
  EventProbabilities out;
  for (size_t e = 0; e <= kScatterEvents; ++e) out[e] = simd::lane(p.p[e], 0);
  return out;
}

}  // namespace

float phong_one_minus_cos_alpha(const glm::vec3& normal, const glm::vec3& wi, const glm::vec3& wo) {
  // 1 - cos(alpha) = |wi - mirror(wo)|^2 / 2, the chord, which keeps its
  // digits at tiny alpha where a float dot product rounds to 1. And
  // wi - mirror(wo) = tangential(wi + wo) + (n.wi - n.wo) n: both parts are
  // symmetric in wi and wo, so f_r(wi, wo) == f_r(wo, wi) bit for bit.
  return simd::lane(phong_one_minus_cos_alpha(splat(normal), splat(wi), splat(wo)), 0);
}

PhongLobes phong_lobes(const PhongParams& p, const glm::vec3& normal, const glm::vec3& wi,
                       const glm::vec3& wo) {
  const PhongLobesLanes f = phong_lobes(splat(p), splat(normal), splat(wi), splat(wo));
  return {simd::lane(f.diffuse, 0), simd::lane(f.glossy, 0), simd::lane(f.diffuse_pdf, 0),
          simd::lane(f.glossy_pdf, 0)};
}

glm::vec3 phong_eval(const PhongParams& p, const glm::vec3& normal, const glm::vec3& wi,
                     const glm::vec3& wo) {
  const PhongLobes lobes = phong_lobes(p, normal, wi, wo);
  return lobes.diffuse + lobes.glossy;
}

glm::vec3 mirror_direction(const glm::vec3& normal, const glm::vec3& wo) {
  return simd::lane(mirror_direction(splat(normal), splat(wo)), 0);
}

glm::vec3 sample_phong_diffuse(const glm::vec3& normal, glm::vec2 u) {
  return simd::lane(sample_phong_diffuse(splat(normal), splat(u.x), splat(u.y)), 0);
}

float phong_diffuse_pdf(const glm::vec3& normal, const glm::vec3& wi) {
  return simd::lane(phong_diffuse_pdf(splat(normal), splat(wi)), 0);
}

glm::vec3 sample_phong_glossy(float exponent, const glm::vec3& normal, const glm::vec3& wo,
                              glm::vec2 u) {
  return simd::lane(
      sample_phong_glossy(splat(exponent), splat(normal), splat(wo), splat(u.x), splat(u.y)), 0);
}

float phong_glossy_pdf(float exponent, const glm::vec3& normal, const glm::vec3& wi,
                       const glm::vec3& wo) {
  return simd::lane(phong_glossy_pdf(splat(exponent), splat(normal), splat(wi), splat(wo)), 0);
}

float phong_glossy_weight(float exponent, float cos_theta_i) {
  return simd::lane(phong_glossy_weight(splat(exponent), splat(cos_theta_i)), 0);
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
  return lane0(event_probabilities(splat(weights)));
}

float scattering_albedo(const EventWeights& weights) {
  return simd::lane(scattering_albedo(splat(weights)), 0);
}

EventProbabilities scattering_probabilities(const EventWeights& weights, float survival) {
  return lane0(scattering_probabilities(splat(weights), simd::splat(survival)));
}

EventChoice choose_event(const EventProbabilities& p, float u) {
  EventProbabilitiesLanes p8;
  for (size_t e = 0; e <= kScatterEvents; ++e) p8.p[e] = simd::splat(p[e]);
  const EventChoiceLanes c = choose_event(p8, simd::splat(u));
  return {static_cast<Event>(hn::ExtractLane(c.event, 0)), simd::lane(c.probability, 0),
          simd::lane(c.remapped_u, 0)};
}

}  // namespace dtracer
