#include "core/render/phong.h"

#include <gtest/gtest.h>

#include <array>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <cmath>
#include <glm/geometric.hpp>
#include <numbers>
#include <vector>

#include "core/sampling/orthonormal_basis.h"
#include "core/sampling/rng.h"
#include "core/sampling/warps.h"
#include "tests/support/chi2.h"

namespace dtracer {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kExponents[] = {0, 1, 10, 100, 1000, 1e4, 1e5, 1e6};

// The world-space glossy sampler against phong_glossy_pdf.
[[maybe_unused]] const int kChi2Tests = chi2::register_tests(1);

bool finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

glm::vec3 random_unit(SampleRng& rng) {
  const glm::vec3 d = sample_uniform_hemisphere(rng.uniform2());
  return rng.uniform() < 0.5f ? d : -d;
}

// A unit vector on the normal's side at `degrees` from it.
glm::vec3 at_angle(const glm::vec3& normal, double degrees) {
  const double t = degrees * kPi / 180;
  return OrthonormalBasis(normal).to_world(glm::vec3(std::sin(t), 0, std::cos(t)));
}

TEST(Phong, IsReciprocal) {
  SampleRng rng(11, 0, 0, 0);
  const PhongParams base{{0.2f, 0.3f, 0.1f}, {0.7f, 0.6f, 0.8f}, 1};
  for (const float n : kExponents) {
    PhongParams p = base;
    p.exponent = n;
    int in_lobe = 0;
    for (int i = 0; i < 20000; ++i) {
      const glm::vec3 normal = random_unit(rng);
      const glm::vec3 wo =
          OrthonormalBasis(normal).to_world(sample_uniform_hemisphere(rng.uniform2()));
      // Half the pairs near the mirror configuration, where the lobe matters.
      const glm::vec3 wi =
          i % 2 ? OrthonormalBasis(normal).to_world(sample_uniform_hemisphere(rng.uniform2()))
                : sample_phong_glossy(n, normal, wo, rng.uniform2());
      const glm::vec3 f = phong_eval(p, normal, wi, wo), g = phong_eval(p, normal, wo, wi);
      ASSERT_TRUE(finite(f));
      // Bit-exact by construction (see phong_one_minus_cos_alpha); 1e-6 leaves room for
      // compilers that contract to FMA.
      ASSERT_NEAR(glm::distance(f, g), 0.0f, 1e-6f * glm::length(f)) << n;
      in_lobe += f.y > 2 * base.kd.y * std::numbers::inv_pi_v<float>;
    }
    EXPECT_GT(in_lobe, 5000) << n;  // the lobe was exercised, not just kd / pi
  }
}

TEST(Phong, IsZeroBelowTheSurfaceAndFiniteEverywhere) {
  SampleRng rng(12, 0, 0, 0);
  const PhongParams base{{0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}, 1};
  const glm::vec3 normal(0, 0, 1);
  for (const float n : kExponents) {
    PhongParams p = base;
    p.exponent = n;
    for (int i = 0; i < 20000; ++i) {
      const glm::vec3 wi = random_unit(rng), wo = random_unit(rng);
      const glm::vec3 f = phong_eval(p, normal, wi, wo);
      ASSERT_TRUE(finite(f));
      if (wi.z <= 0 || wo.z <= 0) {
        ASSERT_EQ(f, glm::vec3(0));
      }
      ASSERT_TRUE(std::isfinite(phong_glossy_pdf(n, normal, wi, wo)));
      ASSERT_TRUE(std::isfinite(phong_diffuse_pdf(normal, wi)));
    }
    // Degenerate pairs: exact mirror, wi = wo, grazing, opposite.
    const glm::vec3 wo = at_angle(normal, 40);
    for (const glm::vec3& wi : {mirror_direction(normal, wo), wo, at_angle(normal, 90), -wo}) {
      ASSERT_TRUE(finite(phong_eval(p, normal, wi, wo))) << n;
      ASSERT_TRUE(std::isfinite(phong_glossy_pdf(n, normal, wi, wo))) << n;
    }
  }
}

// f cos / pdf of a sampled direction is the weight the path tracer applies.
TEST(Phong, SampledDiffuseWeightIsKd) {
  SampleRng rng(13, 0, 0, 0);
  const PhongParams p{{0.8f, 0.4f, 0.1f}, {0, 0, 0}, 1};
  for (int i = 0; i < 20000; ++i) {
    const glm::vec3 normal = random_unit(rng);
    const glm::vec3 wo =
        OrthonormalBasis(normal).to_world(sample_uniform_hemisphere(rng.uniform2()));
    const glm::vec3 wi = sample_phong_diffuse(normal, rng.uniform2());
    const float pdf = phong_diffuse_pdf(normal, wi);
    if (pdf == 0) continue;  // a horizon sample: skipped, as the path tracer does
    const glm::vec3 weight = phong_eval(p, normal, wi, wo) * glm::dot(normal, wi) / pdf;
    ASSERT_NEAR(glm::distance(weight, p.kd), 0.0f, 1e-5f);
  }
}

TEST(Phong, SampledGlossyWeightIsKsTimesTheLobeFactor) {
  SampleRng rng(14, 0, 0, 0);
  for (const float n : kExponents) {
    const PhongParams p{{0, 0, 0}, {0.9f, 0.5f, 0.2f}, n};
    for (int i = 0; i < 20000; ++i) {
      const glm::vec3 normal = random_unit(rng);
      const glm::vec3 wo =
          OrthonormalBasis(normal).to_world(sample_uniform_hemisphere(rng.uniform2()));
      const glm::vec3 wi = sample_phong_glossy(n, normal, wo, rng.uniform2());
      const float pdf = phong_glossy_pdf(n, normal, wi, wo);
      ASSERT_GT(pdf, 0) << n;
      const float cos_i = glm::dot(normal, wi);
      const glm::vec3 estimate = phong_eval(p, normal, wi, wo) * std::max(cos_i, 0.0f) / pdf;
      const glm::vec3 analytic = p.ks * phong_glossy_weight(n, cos_i);
      ASSERT_NEAR(glm::distance(estimate, analytic), 0.0f, 1e-5f * glm::length(analytic)) << n;
      // The pdf from world vectors agrees with the lobe frame's own.
      const glm::vec3 local = OrthonormalBasis(mirror_direction(normal, wo)).to_local(wi);
      ASSERT_NEAR(pdf / phong_lobe_pdf_1mcos(local_one_minus_cos(local), n), 1.0, 1e-3) << n;
    }
  }
}

TEST(Phong, GlossySamplingMatchesItsPdfOnTheSphere) {
  const glm::vec3 normal = glm::normalize(glm::vec3(0.3f, -0.2f, 0.9f));
  const glm::vec3 wo = at_angle(normal, 60);
  chi2::expect_accepted(
      chi2::test_spherical(
          [&](glm::vec2 u) { return sample_phong_glossy(10, normal, wo, u); },
          [&](const glm::vec3& wi) { return phong_glossy_pdf(10, normal, wi, wo); }),
      "glossy n = 10 at 60 deg, world");
  const auto pdf = [&](const glm::vec3& wi) { return phong_glossy_pdf(10, normal, wi, wo); };
  EXPECT_NEAR(chi2::integrate(chi2::sphere_density(pdf), {128, 64}), 1.0, 1e-3);
}

// --- Energy: directional albedo with kd + ks = 1 per channel ---

// Reference albedo of the normalized lobe, (n+2)/(2 pi) int cos^n(alpha)
// max(0, cos theta_i) dw, by quadrature in double. In the lobe frame,
// cos theta_i = A + B cos(phi) with A = cos(alpha) cos(theta_o), B = sin(alpha)
// sin(theta_o), and the phi integral of max(0, A + B cos phi) is closed-form;
// the remaining 1-D integral runs over t = (n+1)(1 - cos alpha), where the
// lobe is ~e^-t at every n, split at the kink alpha = 90 deg - theta_o.
double reference_glossy_albedo(double n, double theta_o) {
  const auto integrand = [&](double t) {
    const double omc = t / (n + 1), cos_a = 1 - omc, sin_a = std::sqrt(omc * (2 - omc));
    const double a = cos_a * std::cos(theta_o), b = sin_a * std::sin(theta_o);
    double ring;
    if (b <= std::abs(a)) {
      ring = a > 0 ? 2 * kPi * a : 0.0;
    } else {
      const double phi0 = std::acos(-a / b);
      ring = 2 * (a * phi0 + b * std::sin(phi0));
    }
    const double lobe = n == 0 ? 1.0 : std::exp(n * std::log1p(-omc));
    return lobe * ring;
  };
  using Quad = boost::math::quadrature::gauss_kronrod<double, 31>;
  const double end = std::min(n + 1, 80.0);  // beyond: e^-80 of the mass
  const double kink = std::min((n + 1) * (1 - std::sin(theta_o)), end);
  const double sum = Quad::integrate(integrand, 0, kink, 15, 1e-12) +
                     Quad::integrate(integrand, kink, end, 15, 1e-12);
  return (n + 2) / (2 * kPi) * sum / (n + 1);
}

TEST(Phong, DirectionalAlbedoIsAtMostOne) {
  const glm::vec3 normal = glm::normalize(glm::vec3(-0.4f, 0.1f, 0.8f));
  const PhongParams base{{0.5f, 0.2f, 0.0f}, {0.5f, 0.8f, 1.0f}, 1};  // kd + ks = 1
  const int count = 50000;
  SampleRng rng(15, 0, 0, 0);
  double worst_z = -1e300;  // max over cases of (mean - 1) / sigma, for the record
  for (const float n : kExponents) {
    PhongParams p = base;
    p.exponent = n;
    for (const double degrees : {0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0, 89.9}) {
      const glm::vec3 wo = at_angle(normal, degrees);
      const double reference_g = reference_glossy_albedo(n, degrees * kPi / 180);
      ASSERT_LE(reference_g, 1 + 1e-9) << n << " " << degrees;
      // One-sample MIS over the two lobes (balance heuristic): f cos / (pdf_d + pdf_g) / 2.
      glm::dvec3 sum(0), sum_sq(0);
      for (int i = 0; i < count; ++i) {
        const glm::vec2 u = rng.uniform2();
        const glm::vec3 wi = rng.uniform() < 0.5f ? sample_phong_diffuse(normal, u)
                                                  : sample_phong_glossy(n, normal, wo, u);
        const float pdf =
            0.5f * (phong_diffuse_pdf(normal, wi) + phong_glossy_pdf(n, normal, wi, wo));
        const glm::vec3 f = phong_eval(p, normal, wi, wo);
        ASSERT_TRUE(finite(f) && std::isfinite(pdf));
        if (pdf == 0) continue;
        const glm::dvec3 x(f * std::max(glm::dot(normal, wi), 0.0f) / pdf);
        ASSERT_TRUE(finite(glm::vec3(x)));
        sum += x;
        sum_sq += x * x;
      }
      const glm::dvec3 mean = sum / double(count);
      const glm::dvec3 sigma =
          glm::sqrt(glm::max(sum_sq / double(count) - mean * mean, glm::dvec3(0)) / double(count));
      for (int c = 0; c < 3; ++c) {
        const double reference = base.kd[c] + base.ks[c] * reference_g;
        EXPECT_LE(mean[c], 1 + 3 * sigma[c] + 1e-6) << n << " " << degrees << " ch " << c;
        if (sigma[c] > 0) worst_z = std::max(worst_z, (mean[c] - 1) / sigma[c]);
        EXPECT_NEAR(mean[c], reference, 5 * sigma[c] + 1e-6) << n << " " << degrees << " ch " << c;
      }
    }
  }
  std::printf("[albedo] max over n, angle, channel of (mean - 1) / sigma: %.2f\n", worst_z);
}

TEST(Phong, AlbedoIsOneAtNormalIncidenceAndFallsTowardsGrazing) {
  for (const float n : kExponents) {
    EXPECT_NEAR(reference_glossy_albedo(n, 0), 1.0, 1e-9) << n;
    double previous = 1.0;
    for (const double degrees : {15.0, 30.0, 45.0, 60.0, 75.0, 85.0, 89.0, 89.9}) {
      const double a = reference_glossy_albedo(n, degrees * kPi / 180);
      EXPECT_LE(a, previous + 1e-12) << n << " " << degrees;
      previous = a;
    }
  }
}

// --- Event choice ---

EventWeights weights_of(glm::vec3 kd, glm::vec3 ks, float r, float t) {
  return phong_event_weights({kd, ks, 10}, r, t);
}

TEST(EventChoice, FollowsMaxChannelProbabilitiesWithAbsorptionForTheRest) {
  const EventWeights w = weights_of({0.3f, 0.2f, 0.1f}, glm::vec3(0.2f), 0.1f, 0.2f);
  const EventProbabilities p = event_probabilities(w);
  EXPECT_FLOAT_EQ(p[0], 0.7f * 0.3f);
  EXPECT_FLOAT_EQ(p[1], 0.7f * 0.2f);
  EXPECT_FLOAT_EQ(p[2], 0.1f);
  EXPECT_FLOAT_EQ(p[3], 0.2f);
  EXPECT_FLOAT_EQ(p[4], 1 - 0.21f - 0.14f - 0.1f - 0.2f);
}

// Over a fine sweep of u, events occur with their probabilities and the
// throughput factor weights[e] / P_e averages to the total albedo: unbiased.
TEST(EventChoice, IsUnbiasedAndNeverAmplifiesWhenWeightsSumBelowOne) {
  const EventWeights w = weights_of({0.9f, 0.05f, 0.05f}, {0.05f, 0.1f, 0.0f}, 0.02f, 0.0f);
  const EventProbabilities p = event_probabilities(w);
  const int steps = 1 << 16;
  std::array<int, kScatterEvents + 1> hits{};
  glm::dvec3 factor_sum(0);
  for (int k = 0; k < steps; ++k) {
    const EventChoice c = choose_event(w, (k + 0.5f) / steps);
    const auto e = static_cast<size_t>(c.event);
    ASSERT_GT(c.probability, 0);
    ASSERT_FLOAT_EQ(c.probability, p[e]);
    ++hits[e];
    if (c.event == Event::kAbsorbed) continue;
    const glm::vec3 factor = w[e] / c.probability;
    ASSERT_LE(std::max({factor.x, factor.y, factor.z}), 1.0f + 1e-6f);
    factor_sum += glm::dvec3(factor);
  }
  for (size_t e = 0; e <= kScatterEvents; ++e) EXPECT_NEAR(hits[e] / double(steps), p[e], 2e-5);
  const glm::dvec3 albedo = glm::dvec3(w[0] + w[1] + w[2] + w[3]);
  EXPECT_NEAR(glm::distance(factor_sum / double(steps), albedo), 0.0, 1e-4);
}

TEST(EventChoice, NormalizesWithoutAbsorptionWhenMaximaSumPastOne) {
  // Red diffuse, green glossy: max(kd + ks) = 1, but the maxima sum to 1.8.
  const EventWeights w = weights_of({0.9f, 0.1f, 0}, {0.1f, 0.9f, 0}, 0, 0);
  const EventProbabilities p = event_probabilities(w);
  EXPECT_EQ(p[4], 0.0f);
  EXPECT_FLOAT_EQ(p[0] + p[1], 1.0f);
  for (const float u : {0.0f, 0.5f, 0.99999f, 0x1.fffffep-1f}) {
    EXPECT_NE(choose_event(w, u).event, Event::kAbsorbed) << u;
  }
}

TEST(EventChoice, AbsorbsEverythingWithoutWeights) {
  const EventChoice c = choose_event(weights_of(glm::vec3(0), glm::vec3(0), 0, 0), 0.3f);
  EXPECT_EQ(c.event, Event::kAbsorbed);
  EXPECT_EQ(c.probability, 1.0f);
}

// The throughput policy's choice: the scattering events share 1 by their
// maxima, absorption is only what the survival probability leaves, and over
// a sweep of u the expected throughput factor is still the albedo.
TEST(EventChoice, AmongScatteringEventsCarriesTheAlbedoAndIsUnbiased) {
  const EventWeights w = weights_of({0.5f, 0.2f, 0.1f}, {0.1f, 0.2f, 0.3f}, 0.1f, 0.0f);
  const float albedo = scattering_albedo(w);
  EXPECT_FLOAT_EQ(albedo, 0.9f * 0.5f + 0.9f * 0.3f + 0.1f);
  for (const float survival : {1.0f, 0.3f}) {
    const EventProbabilities p = scattering_probabilities(w, survival);
    EXPECT_FLOAT_EQ(p[0] + p[1] + p[2] + p[3], survival);
    EXPECT_FLOAT_EQ(p[4], 1.0f - survival);
    EXPECT_FLOAT_EQ(p[0] / p[2], 0.45f / 0.1f);
    const int steps = 1 << 16;
    glm::dvec3 factor_sum(0);
    for (int k = 0; k < steps; ++k) {
      const EventChoice c = choose_event(p, (k + 0.5f) / steps);
      if (c.event == Event::kAbsorbed) continue;
      factor_sum += glm::dvec3(w[static_cast<size_t>(c.event)] / c.probability);
    }
    const glm::dvec3 expected = glm::dvec3(w[0] + w[1] + w[2] + w[3]);
    EXPECT_NEAR(glm::distance(factor_sum / double(steps), expected), 0.0, 2e-4) << survival;
  }
}

TEST(EventChoice, AmongScatteringEventsAbsorbsOnlyWhatCannotScatter) {
  EXPECT_EQ(scattering_probabilities(weights_of(glm::vec3(0), glm::vec3(0), 0, 0), 1.0f)[4], 1.0f);
  const EventWeights w = weights_of(glm::vec3(0.01f), glm::vec3(0), 0, 0);  // a near-black texel
  EXPECT_EQ(scattering_probabilities(w, 1.0f)[0], 1.0f);
  EXPECT_EQ(scattering_probabilities(w, 0.0f)[4], 1.0f);
  EXPECT_EQ(scattering_probabilities(w, 7.0f)[0], 1.0f);  // survival is a probability
}

// The parts MIS weighs separately add up to f_r, and their densities are
// the ones their sampling routines draw with.
TEST(Phong, LobesSumToTheBrdfWithTheirSamplingDensities) {
  SampleRng rng(12, 0, 0, 0);
  for (const float n : kExponents) {
    const PhongParams p{{0.2f, 0.3f, 0.1f}, {0.7f, 0.6f, 0.8f}, n};
    for (int i = 0; i < 5000; ++i) {
      const glm::vec3 normal = random_unit(rng);
      const glm::vec3 wo =
          OrthonormalBasis(normal).to_world(sample_uniform_hemisphere(rng.uniform2()));
      const glm::vec3 wi =
          i % 2 ? random_unit(rng) : sample_phong_glossy(n, normal, wo, rng.uniform2());
      const PhongLobes lobes = phong_lobes(p, normal, wi, wo);
      const glm::vec3 f = phong_eval(p, normal, wi, wo);
      ASSERT_NEAR(glm::distance(lobes.diffuse + lobes.glossy, f), 0.0f, 1e-6f * glm::length(f));
      const bool above = glm::dot(normal, wi) > 0.0f;
      ASSERT_FLOAT_EQ(lobes.diffuse_pdf, above ? phong_diffuse_pdf(normal, wi) : 0.0f);
      ASSERT_FLOAT_EQ(lobes.glossy_pdf, above ? phong_glossy_pdf(n, normal, wi, wo) : 0.0f);
    }
  }
}

// The rescaled u of a choice is uniform again within each event, so one
// stratified number can pick the event and then the direction.
TEST(EventChoice, RemappedUIsUniformWithinEachEvent) {
  const EventWeights w = weights_of(glm::vec3(0.3f), glm::vec3(0.5f), 0.0f, 0.0f);  // 0.2 absorbed
  const int steps = 10000;
  std::array<std::vector<float>, kScatterEvents + 1> remapped;
  for (int k = 0; k < steps; ++k) {
    const EventChoice c = choose_event(w, (k + 0.5f) / steps);
    ASSERT_GE(c.remapped_u, 0.0f);
    ASSERT_LT(c.remapped_u, 1.0f);
    remapped[static_cast<size_t>(c.event)].push_back(c.remapped_u);
  }
  for (const auto& us : remapped) {
    for (size_t i = 0; i < us.size(); ++i) {  // evenly spread u stay evenly spread
      ASSERT_NEAR(us[i], (i + 0.5f) / us.size(), 1e-3f);
    }
  }
  EXPECT_EQ(remapped[size_t(Event::kDiffuse)].size(), 3000u);
  EXPECT_EQ(remapped[size_t(Event::kAbsorbed)].size(), 2000u);
}

}  // namespace
}  // namespace dtracer
