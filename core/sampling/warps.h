// Warps from the unit square to the distributions the path tracer samples,
// with their densities. Pure functions: the caller passes u in [0,1)^2.
// Local directions have z along the frame's axis (see frame.h).
#pragma once

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace dtracer {

// Shirley-Chiu concentric map onto the unit disk: area preserving, low distortion.
glm::vec2 sample_concentric_disk(glm::vec2 u);

// Cosine-weighted hemisphere about +z (Malley's method). A u on the square's
// border lands on the horizon, where the pdf is 0: callers skip pdf-0 samples.
glm::vec3 sample_cosine_hemisphere(glm::vec2 u);
// cos(theta) / pi above the horizon, 0 below (thesis eq. 3.41).
float cosine_hemisphere_pdf(float cos_theta);

// Uniform over the hemisphere about +z; 1 / (2 pi) above the horizon.
glm::vec3 sample_uniform_hemisphere(glm::vec2 u);
float uniform_hemisphere_pdf(float cos_theta);

// 1 - cos(theta) of a unit local direction, without the cancellation of
// 1 - d.z near the axis (where float d.z rounds to 1 below ~3e-4 rad).
float local_one_minus_cos(const glm::vec3& d);

// cos(alpha)^n given 1 - cos(alpha), accurate for n up to 1e6 and beyond.
// Zero for cos(alpha) <= 0: the lobe lives on the hemisphere about its axis,
// for every n including n = 0 (the limit of 0^n as n -> 0+).
float cos_power(float one_minus_cos, float n);

// Phong lobe about +z with pdf (n+1)/(2 pi) cos^n(alpha) (thesis eq. 3.47).
// Never NaN, unit length to 1e-6, never below the lobe's horizon, for n >= 0.
glm::vec3 sample_phong_lobe(glm::vec2 u, float n);
// The lobe's pdf. Prefer the 1 - cos form: at n = 1e6 the lobe is ~1e-3 rad
// wide, and a cos(alpha) in float has already lost the digits that matter.
float phong_lobe_pdf_1mcos(float one_minus_cos_alpha, float n);
float phong_lobe_pdf(float cos_alpha, float n);

// Uniform point on a triangle as barycentrics (b0, b1, b2), b0 + b1 + b2 = 1:
// Heitz 2019, "A Low-Distortion Map Between Triangle and Square". Piecewise
// linear, so exactly uniform, and neighbouring u stay neighbours.
glm::vec3 sample_uniform_triangle(glm::vec2 u);

// Veach's power heuristic (beta = 2): the weight of a sample drawn with
// density `own` where another technique draws the same point with density
// `other`. An infinite `own` marks a sample no other technique can draw
// (weight 1); the two weights of a point sum to 1.
float power_heuristic(float own, float other);

}  // namespace dtracer
