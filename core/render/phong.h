// The modified Phong BRDF of SCENE-CONVENTIONS.md,
//   f_r(wi, wo) = kd / pi + ks (n+2) / (2 pi) max(0, cos alpha)^n,
// alpha between wi and the mirror of wo, with the sampling routines and the
// per-event choice the path tracer's Russian roulette uses.
//
// Two-sidedness is the caller's: every function takes the shading normal
// already flipped to wo's side. Directions are unit vectors pointing away
// from the surface; a wi or wo below the surface gets f_r = 0.
#pragma once

#include <array>
#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace dtracer {

struct PhongParams {
  glm::vec3 kd{0.0f};
  glm::vec3 ks{0.0f};
  float exponent = 1.0f;  // n >= 0
};

glm::vec3 phong_eval(const PhongParams& p, const glm::vec3& normal, const glm::vec3& wi,
                     const glm::vec3& wo);

// f_r split into its two parts, each with the solid-angle density its own
// sampling routine (below) gives wi: multiple importance sampling weighs a
// light sample against each part's sampling separately.
struct PhongLobes {
  glm::vec3 diffuse{0.0f};  // kd / pi
  glm::vec3 glossy{0.0f};   // ks (n+2) / (2 pi) cos^n alpha
  float diffuse_pdf = 0.0f;
  float glossy_pdf = 0.0f;
};
PhongLobes phong_lobes(const PhongParams& p, const glm::vec3& normal, const glm::vec3& wi,
                       const glm::vec3& wo);

// 1 - cos(alpha), accurate for tiny alpha and exactly symmetric in (wi, wo).
float phong_one_minus_cos_alpha(const glm::vec3& normal, const glm::vec3& wi, const glm::vec3& wo);

glm::vec3 mirror_direction(const glm::vec3& normal, const glm::vec3& wo);

// Diffuse part: cosine-weighted about the normal; f cos / pdf = kd.
glm::vec3 sample_phong_diffuse(const glm::vec3& normal, glm::vec2 u);
float phong_diffuse_pdf(const glm::vec3& normal, const glm::vec3& wi);

// Glossy part: the Phong lobe about mirror_direction(normal, wo). Part of the
// lobe can lie below the surface; such a wi has f_r = 0 (weight 0: absorbed).
glm::vec3 sample_phong_glossy(float exponent, const glm::vec3& normal, const glm::vec3& wo,
                              glm::vec2 u);
float phong_glossy_pdf(float exponent, const glm::vec3& normal, const glm::vec3& wi,
                       const glm::vec3& wo);
// f_glossy cos(theta_i) / pdf for a lobe-sampled wi, as a factor of ks:
// (n+2)/(n+1) cos(theta_i), 0 below the surface. The cos^n terms cancel.
float phong_glossy_weight(float exponent, float cos_theta_i);

// --- Event choice (thesis Russian roulette) ---
enum class Event : uint8_t { kDiffuse, kGlossy, kMirror, kTransmission, kAbsorbed };
inline constexpr size_t kScatterEvents = 4;  // all but kAbsorbed

// The RGB energy fraction each scatter event carries, indexed by Event:
// (1-r-t) kd, (1-r-t) ks, r, t. A path that picks event e with probability
// P_e multiplies its throughput by weights[e] / P_e (times the direction
// sampling's own weight, e.g. phong_glossy_weight).
using EventWeights = std::array<glm::vec3, kScatterEvents>;
EventWeights phong_event_weights(const PhongParams& p, float reflection, float refraction);

// P_e proportional to max-channel(weights[e]); absorption takes the rest.
// If the maxima sum past 1 (differently coloured kd and ks), they are
// normalized and nothing is absorbed. Indexed by Event, kAbsorbed last.
using EventProbabilities = std::array<float, kScatterEvents + 1>;
EventProbabilities event_probabilities(const EventWeights& weights);

// The same choice among the scattering events only (P_e proportional to
// max-channel(weights[e]), summing to 1), then scaled by `survival`, the
// probability that the path goes on at all; absorption takes 1 - survival.
// A path that survives is multiplied by the event's albedo, not killed in
// proportion to it: the survival decision is made on the throughput instead
// (the path tracer's Roulette::kThroughput).
EventProbabilities scattering_probabilities(const EventWeights& weights, float survival);
// The sum of the event maxima: the share of energy the surface keeps in its
// brightest channel (at most 1 for the materials the contract allows).
float scattering_albedo(const EventWeights& weights);

struct EventChoice {
  Event event;
  float probability;  // of the chosen event (> 0)
  float remapped_u;   // u rescaled within the event's interval: uniform in [0, 1) again
};
EventChoice choose_event(const EventProbabilities& probabilities, float u);
inline EventChoice choose_event(const EventWeights& weights, float u) {
  return choose_event(event_probabilities(weights), u);
}

}  // namespace dtracer
