#include "core/sampling/warps.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <glm/geometric.hpp>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "core/sampling/discrete_cdf.h"
#include "core/sampling/orthonormal_basis.h"
#include "core/sampling/rng.h"
#include "tests/support/chi2.h"

namespace dtracer {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kLobeExponents[] = {0, 1, 10, 100, 1000, 1e4, 1e6};

// Every chi-square test below that must pass: cosine and uniform
// hemisphere, 7 Phong lobes in scaled coordinates, the n = 10 lobe on the
// sphere, triangle points, area-weighted triangle choice, and points on a
// tiled light. (The negative controls are not counted: they must fail.)
[[maybe_unused]] const int kChi2Tests = chi2::register_tests(6 + std::size(kLobeExponents));

// --- Frame ---

TEST(OrthonormalBasis, IsRightHandedOrthonormalForAnyNormal) {
  SampleRng rng(3, 0, 0, 0);
  std::vector<glm::vec3> normals = {{0, 0, 1},
                                    {0, 0, -1},
                                    {1, 0, 0},
                                    {0, -1, 0},
                                    glm::normalize(glm::vec3(1e-4f, 0, -1)),
                                    glm::normalize(glm::vec3(0, 1e-7f, -1))};
  for (int i = 0; i < 10000; ++i)
    normals.push_back(
        OrthonormalBasis({0, 0, 1}).to_world(sample_uniform_hemisphere(rng.uniform2())) *
        (i % 2 ? 1.0f : -1.0f));
  for (const glm::vec3& n : normals) {
    const OrthonormalBasis f(n);
    ASSERT_NEAR(glm::length(f.s), 1.0f, 1e-6f);
    ASSERT_NEAR(glm::length(f.t), 1.0f, 1e-6f);
    ASSERT_NEAR(glm::dot(f.s, f.t), 0.0f, 1e-6f);
    ASSERT_NEAR(glm::dot(f.s, f.n), 0.0f, 1e-6f);
    ASSERT_NEAR(glm::dot(f.t, f.n), 0.0f, 1e-6f);
    ASSERT_NEAR(glm::distance(glm::cross(f.s, f.t), f.n), 0.0f, 1e-6f);
    const glm::vec3 v(0.3f, -0.5f, 0.81f);
    ASSERT_NEAR(glm::distance(f.to_world(f.to_local(v)), v), 0.0f, 1e-6f);
  }
}

// --- Cosine and uniform hemisphere ---

TEST(CosineHemisphere, MatchesItsPdf) {
  chi2::expect_accepted(
      chi2::test_spherical(sample_cosine_hemisphere,
                           [](const glm::vec3& d) { return cosine_hemisphere_pdf(d.z); }),
      "cosine hemisphere");
}

TEST(UniformHemisphere, MatchesItsPdf) {
  chi2::expect_accepted(
      chi2::test_spherical(sample_uniform_hemisphere,
                           [](const glm::vec3& d) { return uniform_hemisphere_pdf(d.z); }),
      "uniform hemisphere");
}

// The helper must be able to fail: uniform samples against the cosine pdf.
TEST(Chi2Helper, RejectsUniformSamplesAgainstTheCosinePdf) {
  chi2::expect_rejected(
      chi2::test_spherical(sample_uniform_hemisphere,
                           [](const glm::vec3& d) { return cosine_hemisphere_pdf(d.z); }),
      "uniform vs cosine pdf");
}

TEST(Chi2Helper, FailsOnSamplesWhereThePdfIsZero) {
  // The cosine pdf is 0 below the horizon: mirrored samples are stray.
  const chi2::Result r = chi2::test_spherical(
      [](glm::vec2 u) { return -sample_cosine_hemisphere(u); },
      [](const glm::vec3& d) { return cosine_hemisphere_pdf(-d.z); }, {}, 1000);
  EXPECT_EQ(r.p_value, 1.0);  // the mirrored pdf is right ...
  const chi2::Result bad =
      chi2::test_spherical([](glm::vec2 u) { return -sample_cosine_hemisphere(u); },
                           [](const glm::vec3& d) { return cosine_hemisphere_pdf(d.z); }, {}, 1000);
  EXPECT_EQ(bad.stray, 1000);  // ... the unmirrored one is refused outright
  EXPECT_EQ(bad.p_value, 0.0);
}

TEST(Chi2Helper, PoolsSparseCells) {
  const std::vector<double> observed = {100, 95, 2, 1, 3, 0};
  const std::vector<double> expected = {98, 97, 1.5, 1.5, 2.5, 0};
  const chi2::Result r = chi2::from_counts(observed, expected);
  EXPECT_EQ(r.pooled_cells, 3);  // 5.5 expected in the pool: a cell of its own
  EXPECT_EQ(r.dof, 2);
  EXPECT_NEAR(r.statistic, 4.0 / 98 + 4.0 / 97 + 0.25 / 5.5, 1e-12);
}

TEST(CosineHemisphere, PdfIntegratesToOne) {
  const auto pdf = [](const glm::vec3& d) { return cosine_hemisphere_pdf(d.z); };
  EXPECT_NEAR(chi2::integrate(chi2::sphere_density(pdf), {64, 32}), 1.0, 1e-3);
  const auto uniform = [](const glm::vec3& d) { return uniform_hemisphere_pdf(d.z); };
  EXPECT_NEAR(chi2::integrate(chi2::sphere_density(uniform), {64, 32}), 1.0, 1e-3);
}

// --- Phong lobe ---

// The lobe in its own scaled coordinates. At n = 1e6 the lobe is ~1e-3 rad
// wide (1 - cos alpha ~ 1e-6): on a (cos theta, phi) grid every sample would
// fall into one cell. Here x = (1 - exp(-(n+1)(1 - cos))) / (1 - exp(-(n+1)))
// and y = phi / (2 pi): (n+1)(1 - cos alpha) is close to exponentially
// distributed for large n, so x is near uniform and all cells see the lobe's
// shape. It is not the sampler's own inverse cdf (that is cos^(n+1)), so
// for small n x is far from uniform; either way the expected counts come
// from the pdf under test through the map's Jacobian, not from the sampler.
struct LobeCoordinates {
  double n;

  double scale() const { return -std::expm1(-(n + 1)); }

  glm::dvec2 to_square(const glm::vec3& d) const {
    const double x = d.x, y = d.y, z = d.z;
    const double one_minus_cos = z > 0 ? (x * x + y * y) / (1 + z) : 1 - z;
    double phi = std::atan2(y, x);
    if (phi < 0) phi += 2 * kPi;
    return {-std::expm1(-(n + 1) * one_minus_cos) / scale(), phi / (2 * kPi)};
  }

  // Density per unit square of directions whose pdf is `pdf(1 - cos)`:
  // dw = d(1 - cos) dphi, d(1 - cos)/dx = c / ((n+1)(1 - c x)), dphi/dy = 2 pi.
  double density(glm::dvec2 p, float pdf_exponent) const {
    const double c = scale();
    const double one_minus_cos = -std::log1p(-c * p.x) / (n + 1);
    const double pdf = phong_lobe_pdf_1mcos(static_cast<float>(one_minus_cos), pdf_exponent);
    return pdf * 2 * kPi * c / ((n + 1) * (1 - c * p.x));
  }
};

chi2::Result test_lobe(float sampled_n, float claimed_n) {
  const LobeCoordinates coords{claimed_n};
  return chi2::test_planar(
      [&](glm::vec2 u) { return coords.to_square(sample_phong_lobe(u, sampled_n)); },
      [&](glm::dvec2 p) { return coords.density(p, claimed_n); });
}

class PhongLobe : public testing::TestWithParam<float> {};

TEST_P(PhongLobe, MatchesItsPdfInScaledCoordinates) {
  char what[40];
  std::snprintf(what, sizeof what, "phong lobe n = %g", GetParam());
  chi2::expect_accepted(test_lobe(GetParam(), GetParam()), what);
}

TEST_P(PhongLobe, PdfIntegratesToOneInScaledCoordinates) {
  const LobeCoordinates coords{GetParam()};
  const double integral =
      chi2::integrate([&](glm::dvec2 p) { return coords.density(p, GetParam()); }, {64, 32});
  EXPECT_NEAR(integral, 1.0, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Exponents, PhongLobe, testing::ValuesIn(kLobeExponents));

// A 10% error in the exponent is caught.
TEST(Chi2Helper, RejectsALobeWithTheWrongExponent) {
  chi2::expect_rejected(test_lobe(1000, 1100), "lobe n=1000 vs pdf n=1100");
}

TEST(PhongLobe, MatchesItsPdfOnTheSphere) {
  chi2::expect_accepted(
      chi2::test_spherical(
          [](glm::vec2 u) { return sample_phong_lobe(u, 10); },
          [](const glm::vec3& d) { return phong_lobe_pdf_1mcos(local_one_minus_cos(d), 10); }),
      "phong lobe n = 10, sphere");
}

// Plain (cos theta, phi) quadrature, fine enough in theta for n <= 1000.
TEST(PhongLobe, PdfIntegratesToOneOnTheSphere) {
  for (const float n : {0.0f, 1.0f, 10.0f, 100.0f, 1000.0f}) {
    const auto pdf = [n](const glm::vec3& d) {
      return phong_lobe_pdf_1mcos(local_one_minus_cos(d), n);
    };
    EXPECT_NEAR(chi2::integrate(chi2::sphere_density(pdf), {4, 2048}), 1.0, 1e-3) << n;
  }
}

TEST(PhongLobe, IsUnitFiniteAndInsideTheLobeEvenAtExtremes) {
  std::vector<glm::vec2> us;
  for (const float x : {0.0f, 1e-30f, 1e-7f, 0x1p-24f, 0.5f, 0x1.fffffep-1f, 1.0f}) {
    for (const float y : {0.0f, 0.25f, 0.5f, 0x1.fffffep-1f}) us.push_back({x, y});
  }
  SampleRng rng(5, 0, 0, 0);
  for (int i = 0; i < 20000; ++i) us.push_back(rng.uniform2());
  for (const float n : {0.0f, 1e-3f, 0.5f, 1.0f, 10.0f, 1e3f, 1e5f, 1e6f, 1e7f, 1e8f}) {
    for (const glm::vec2 u : us) {
      const glm::vec3 d = sample_phong_lobe(u, n);
      ASSERT_TRUE(std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z)) << n;
      ASSERT_NEAR(glm::length(glm::dvec3(d)), 1.0, 1e-6) << n << " " << u.x;
      ASSERT_GE(d.z, 0.0f);
      const float pdf = phong_lobe_pdf_1mcos(local_one_minus_cos(d), n);
      ASSERT_TRUE(std::isfinite(pdf) && pdf > 0) << n << " " << u.x << " " << u.y;
    }
  }
}

TEST(PhongLobe, OneMinusCosKeepsItsDigitsAtHighExponents) {
  // cos = (1 - u)^(1/(n+1)), so (n+1)(1 - cos) -> -log(1 - u) as n grows.
  const glm::vec3 d = sample_phong_lobe({0.5f, 0.0f}, 1e6f);
  EXPECT_NEAR(local_one_minus_cos(d) * (1e6 + 1), std::log(2.0), 1e-5);
  EXPECT_NEAR(d.x, std::sqrt(2 * std::log(2.0) / (1e6 + 1)), 1e-8);
  // The cos form agrees where a float cos still carries the digits.
  for (const float c : {0.0f, 0.3f, 0.9f, 1.0f}) {
    EXPECT_FLOAT_EQ(phong_lobe_pdf(c, 10), phong_lobe_pdf_1mcos(1 - c, 10));
  }
  EXPECT_FLOAT_EQ(phong_lobe_pdf(0.5f, 3), 4 / (2 * std::numbers::pi_v<float>)*0.125f);
  EXPECT_EQ(phong_lobe_pdf(-0.1f, 3), 0.0f);
  EXPECT_EQ(phong_lobe_pdf(-0.1f, 0), 0.0f);
}

// --- Triangles ---

TEST(UniformTriangle, BarycentricsAreValid) {
  SampleRng rng(6, 0, 0, 0);
  std::vector<glm::vec2> us = {{0, 0}, {0x1.fffffep-1f, 0x1.fffffep-1f}, {0, 0x1.fffffep-1f}};
  for (int i = 0; i < 100000; ++i) us.push_back(rng.uniform2());
  for (const glm::vec2 u : us) {
    const glm::vec3 b = sample_uniform_triangle(u);
    ASSERT_GE(b.x, 0.0f);
    ASSERT_GE(b.y, 0.0f);
    ASSERT_GE(b.z, 0.0f);
    ASSERT_NEAR(b.x + b.y + b.z, 1.0f, 1e-6f);
  }
}

// Points b1 e1 + b2 e2 of the unit right triangle, seen in collapsed (Duffy)
// coordinates s = b1 + b2, t = b2 / s: a square, with density 2 s for a
// uniform triangle. Unrelated to Heitz's map, so the test is not circular.
TEST(UniformTriangle, IsUniform) {
  chi2::expect_accepted(chi2::test_planar(
                            [](glm::vec2 u) {
                              const glm::dvec3 b(sample_uniform_triangle(u));
                              const double s = b.y + b.z;
                              return glm::dvec2(s, s > 0 ? b.z / s : 0.0);
                            },
                            [](glm::dvec2 p) { return 2 * p.x; }, {32, 32}),
                        "uniform triangle");
}

// --- Area-weighted triangle choice ---

double triangle_area(const glm::dvec2& a, const glm::dvec2& b, const glm::dvec2& c) {
  return 0.5 * std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
}

TEST(DiscreteCdf, PicksTrianglesByArea) {
  // 200 triangles with areas over six decades, and one degenerate.
  SampleRng rng(8, 0, 0, 0);
  std::vector<float> areas;
  for (int i = 0; i < 200; ++i) {
    const double scale = std::pow(10.0, -3.0 * rng.uniform());
    const glm::dvec2 a(rng.uniform2()), b(rng.uniform2()), c(rng.uniform2());
    areas.push_back(static_cast<float>(triangle_area(a * scale, b * scale, c * scale)));
  }
  areas[17] = 0.0f;
  const DiscreteCdf cdf(areas);
  double total = 0;
  for (const float a : areas) total += a;

  const int64_t count = 1'000'000;
  std::vector<double> observed(areas.size(), 0), expected(areas.size(), 0);
  SampleRng draws(9, 0, 0, 0);
  for (int64_t k = 0; k < count; ++k) {
    const DiscreteCdf::Sample s = cdf.sample(draws.uniform());
    ASSERT_EQ(s.pmf, cdf.pmf(s.index));
    ASSERT_LT(s.remapped_u, 1.0f);
    observed[s.index] += 1;
  }
  for (size_t i = 0; i < areas.size(); ++i) expected[i] = count * areas[i] / total;
  EXPECT_EQ(observed[17], 0);
  chi2::expect_accepted(chi2::from_counts(observed, expected), "triangle choice by area");

  double pmf_sum = 0;
  for (uint32_t i = 0; i < cdf.size(); ++i) {
    pmf_sum += cdf.pmf(i);
    EXPECT_NEAR(cdf.pmf(i), areas[i] / total, 1e-6);
  }
  EXPECT_NEAR(pmf_sum, 1.0, 1e-6);
  EXPECT_EQ(cdf.pmf(17), 0.0f);
}

// Several distributions in one table (one per area light): each is picked
// by its own weights, whatever its size and wherever it sits in the table
// (the vector search gathers from each distribution's own begin).
TEST(DiscreteCdf, EachDistributionOfATableFollowsItsOwnWeights) {
  SampleRng rng(10, 0, 0, 0);
  std::vector<std::vector<float>> distributions;
  for (const size_t size : {3, 4, 17, 200, 6}) {
    std::vector<float> weights;
    for (size_t i = 0; i < size; ++i) weights.push_back(std::pow(10.0f, -2.0f * rng.uniform()));
    weights[size / 2] = 0.0f;
    distributions.push_back(weights);
  }
  const DiscreteCdf cdf(distributions);
  SampleRng draws(11, 0, 0, 0);
  for (uint32_t d = 0; d < distributions.size(); ++d) {
    const std::vector<float>& weights = distributions[d];
    ASSERT_EQ(cdf.size(d), weights.size());
    double total = 0;
    for (const float w : weights) total += w;
    const int64_t count = 200'000;
    std::vector<double> observed(weights.size(), 0), expected(weights.size(), 0);
    for (int64_t k = 0; k < count; ++k) {
      const DiscreteCdf::Sample s = cdf.sample(d, draws.uniform());
      ASSERT_LT(s.index, weights.size());
      ASSERT_EQ(s.pmf, cdf.pmf(d, s.index));
      ASSERT_LT(s.remapped_u, 1.0f);
      observed[s.index] += 1;
    }
    for (size_t i = 0; i < weights.size(); ++i) {
      expected[i] = count * weights[i] / total;
      EXPECT_NEAR(cdf.pmf(d, static_cast<uint32_t>(i)), weights[i] / total, 1e-6);
    }
    EXPECT_EQ(observed[weights.size() / 2], 0);
    const std::string name = "distribution " + std::to_string(d) + " of a table";
    chi2::expect_accepted(chi2::from_counts(observed, expected), name.c_str());
  }
}

TEST(DiscreteCdf, RejectsBadWeights) {
  EXPECT_THROW(DiscreteCdf(std::vector<float>{}), std::invalid_argument);
  EXPECT_THROW(DiscreteCdf(std::vector<float>{0, 0}), std::invalid_argument);
  EXPECT_THROW(DiscreteCdf(std::vector<float>{1, -1}), std::invalid_argument);
  EXPECT_THROW(DiscreteCdf(std::vector<float>{1, NAN}), std::invalid_argument);
  EXPECT_THROW(DiscreteCdf(std::vector<float>{1, INFINITY}), std::invalid_argument);
}

TEST(DiscreteCdf, SkipsZeroWeightsAtBothEnds) {
  const DiscreteCdf cdf(std::vector<float>{0, 3, 0, 1, 0});
  EXPECT_EQ(cdf.sample(0.0f).index, 1u);
  EXPECT_EQ(cdf.sample(0.75f).index, 3u);
  EXPECT_EQ(cdf.sample(1.0f).index, 3u);
  EXPECT_EQ(cdf.sample(0.375f).remapped_u, 0.5f);
}

// The light sampler's path: pick a triangle by area (u.x), reuse the
// remapped u.x for a uniform point on it. Over a light that tiles the unit
// square with triangles of very unequal size, the points must be uniform,
// and pmf / area must be 1 / A_total for every triangle.
TEST(DiscreteCdf, AreaChoiceThenUniformPointIsUniformOverTheLight) {
  const glm::dvec2 centre(0.37, 0.61);
  const std::vector<glm::dvec2> rim = {{0, 0},   {0.5, 0}, {0.52, 0}, {1, 0},
                                       {1, 0.9}, {1, 1},   {0.1, 1},  {0, 1}};
  std::vector<float> areas;
  for (size_t k = 0; k < rim.size(); ++k) {
    areas.push_back(static_cast<float>(triangle_area(centre, rim[k], rim[(k + 1) % rim.size()])));
  }
  const DiscreteCdf cdf(areas);
  for (uint32_t k = 0; k < cdf.size(); ++k) EXPECT_NEAR(cdf.pmf(k) / areas[k], 1.0, 1e-5);

  const auto point = [&](glm::vec2 u) {
    const DiscreteCdf::Sample pick = cdf.sample(u.x);
    const glm::dvec3 b(sample_uniform_triangle({pick.remapped_u, u.y}));
    const glm::dvec2 p =
        b.x * centre + b.y * rim[pick.index] + b.z * rim[(pick.index + 1) % rim.size()];
    // The light is the closed square; its far edges have measure zero.
    return glm::min(p, glm::dvec2(std::nextafter(1.0, 0.0)));
  };
  chi2::expect_accepted(chi2::test_planar(point, [](glm::dvec2) { return 1.0; }, {32, 32}),
                        "tiled light, area + point");
}

// The two weights of a point sum to 1 for densities across 40 decades and
// the limits: a density of 0 draws nothing, an infinite one is alone.
TEST(PowerHeuristic, WeightsSumToOneAndHandleTheLimits) {
  EXPECT_FLOAT_EQ(power_heuristic(1.0f, 1.0f), 0.5f);
  EXPECT_FLOAT_EQ(power_heuristic(3.0f, 1.0f), 0.9f);  // 9 / (9 + 1)
  for (float a : {1e-20f, 1e-3f, 1.0f, 7.0f, 1e5f, 1e20f}) {
    for (float b : {1e-20f, 1e-3f, 1.0f, 7.0f, 1e5f, 1e20f}) {
      EXPECT_NEAR(power_heuristic(a, b) + power_heuristic(b, a), 1.0f, 1e-6f) << a << " " << b;
    }
  }
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(power_heuristic(0.0f, 1.0f), 0.0f);
  EXPECT_EQ(power_heuristic(0.0f, 0.0f), 0.0f);
  EXPECT_EQ(power_heuristic(2.0f, 0.0f), 1.0f);
  EXPECT_EQ(power_heuristic(inf, 5.0f), 1.0f);
  EXPECT_EQ(power_heuristic(inf, inf), 1.0f);
  EXPECT_EQ(power_heuristic(5.0f, inf), 0.0f);
}

// The kernel's math is the same correctly rounded operations in both its
// widths (core/sampling/simd.h), so its bits must depend neither on the CPU
// that runs it (an AVX2 or AVX-512 node of one farm) nor on the width. A
// digest of the warps' outputs over a fixed grid of inputs, pinned here and
// checked by both test binaries (eight lanes, and sixteen in
// dtracer_kernel_tests_avx512): a CPU or a width that gave different bits
// fails this test. (A deliberate change of the math changes it too; then pin
// the new digest.)
TEST(KernelMath, GivesThePinnedBitsOnThisCpu) {
  uint64_t digest = 1469598103934665603ull;  // FNV-1a
  const auto add = [&](float v) {
    uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    digest = (digest ^ bits) * 1099511628211ull;
  };
  for (int i = 0; i < 64; ++i) {
    for (int j = 0; j < 64; ++j) {
      const glm::vec2 u{(static_cast<float>(i) + 0.37f) / 64.0f,
                        (static_cast<float>(j) + 0.61f) / 64.0f};
      const glm::vec3 c = sample_cosine_hemisphere(u);
      const glm::vec3 p = sample_phong_lobe(u, std::exp2(static_cast<float>(j % 21)));
      for (const float v : {c.x, c.y, c.z, p.x, p.y, p.z}) add(v);
      add(cos_power(u.x, 1000.0f * u.y));
      add(phong_lobe_pdf_1mcos(u.x * 0.01f, 1e4f * u.y));
      add(power_heuristic(u.x, u.y));
      const OrthonormalBasis basis(glm::normalize(glm::vec3(u.x - 0.5f, u.y - 0.5f, 0.3f)));
      for (const float v : {basis.s.x, basis.s.y, basis.s.z, basis.t.x, basis.t.y}) add(v);
    }
  }
  EXPECT_EQ(digest, 0x2fe779c567f39071ull) << std::hex << digest;
}

}  // namespace
}  // namespace dtracer
