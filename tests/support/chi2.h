// Pearson chi-square goodness-of-fit tests for sampling routines, after
// Mitsuba 3's and pbrt-v4's: histogram many samples over a 2-D domain, get
// each cell's expected count by integrating the claimed pdf over the cell,
// pool sparse cells, and reject when the p-value is below a Sidak-corrected
// significance level shared by every chi-square test of the suite.
//
// Header-only: the CMake GLOB compiles only tests/*_test.cpp.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/sampling/rng.h"

namespace dtracer::chi2 {

struct Result {
  double statistic = 0.0;
  int dof = 0;
  double p_value = 1.0;
  int pooled_cells = 0;     // cells with expected count < 5, merged into one
  int64_t stray = 0;        // samples where the pdf claims nothing can land
  double expected_sum = 0;  // sum of expected counts (the pdf's integral x N)

  std::string describe() const {
    char text[160];
    std::snprintf(text, sizeof text, "chi2 = %.1f, dof = %d, p = %.4f, pooled %d, stray %lld",
                  statistic, dof, p_value, pooled_cells, static_cast<long long>(stray));
    return text;
  }
};

// Pearson's statistic. A sample in a cell with expected count 0 is an
// outright failure (p = 0). Cells expecting fewer than `min_expected`
// samples break the chi-square approximation, so they are pooled into one
// cell (merged into the sparsest regular cell if still too small).
inline Result from_counts(std::span<const double> observed, std::span<const double> expected,
                          double min_expected = 5.0) {
  Result r;
  std::vector<std::pair<double, double>> cells;  // (observed, expected)
  double pooled_obs = 0, pooled_exp = 0;
  for (size_t i = 0; i < observed.size(); ++i) {
    r.expected_sum += expected[i];
    if (!(expected[i] > 0.0)) {
      r.stray += static_cast<int64_t>(observed[i]);
    } else if (expected[i] < min_expected) {
      pooled_obs += observed[i];
      pooled_exp += expected[i];
      ++r.pooled_cells;
    } else {
      cells.emplace_back(observed[i], expected[i]);
    }
  }
  if (pooled_exp >= min_expected || (pooled_exp > 0 && cells.empty())) {
    cells.emplace_back(pooled_obs, pooled_exp);
  } else if (pooled_exp > 0) {
    auto sparsest = std::min_element(cells.begin(), cells.end(),
                                     [](auto& a, auto& b) { return a.second < b.second; });
    sparsest->first += pooled_obs;
    sparsest->second += pooled_exp;
  }
  for (const auto& [o, e] : cells) r.statistic += (o - e) * (o - e) / e;
  r.dof = static_cast<int>(cells.size()) - 1;
  if (r.stray > 0) {
    r.statistic = std::numeric_limits<double>::infinity();
    r.p_value = 0.0;
  } else if (r.dof > 0) {
    r.p_value =
        boost::math::cdf(boost::math::complement(boost::math::chi_squared(r.dof), r.statistic));
  }
  return r;
}

// --- Planar domain: histogram coordinates in [0,1)^2 ---

using Density = std::function<double(glm::dvec2)>;  // per unit area of the square

struct Grid {
  int nx = 64, ny = 32;
  int cells() const { return nx * ny; }
};

// Integral of `density` over each cell (row-major, y outer): 5x5-point
// Gauss-Legendre per cell, exact for polynomials of degree 9 in each axis.
inline std::vector<double> cell_integrals(const Density& density, Grid g) {
  static constexpr double kNode[5] = {-0.9061798459386640, -0.5384693101056831, 0.0,
                                      0.5384693101056831, 0.9061798459386640};
  static constexpr double kWeight[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                                        0.4786286704993665, 0.2369268850561891};
  const double hx = 1.0 / g.nx, hy = 1.0 / g.ny;
  std::vector<double> out(g.cells(), 0.0);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      double sum = 0;
      for (int a = 0; a < 5; ++a) {
        for (int b = 0; b < 5; ++b) {
          const glm::dvec2 p((i + 0.5 * (1 + kNode[a])) * hx, (j + 0.5 * (1 + kNode[b])) * hy);
          sum += kWeight[a] * kWeight[b] * density(p);
        }
      }
      out[j * g.nx + i] = 0.25 * hx * hy * sum;
    }
  }
  return out;
}

inline double integrate(const Density& density, Grid g) {
  double total = 0;
  for (const double c : cell_integrals(density, g)) total += c;
  return total;
}

// Draws `count` samples point(u), u from a fixed-seed SampleRng, bins them
// (a point outside [0,1)^2 or NaN is stray) and tests them against density.
inline Result test_planar(const std::function<glm::dvec2(glm::vec2)>& point, const Density& density,
                          Grid g = {}, int64_t count = 1'000'000, uint64_t seed = 1) {
  std::vector<double> observed(g.cells() + 1, 0.0), expected(g.cells() + 1, 0.0);
  SampleRng rng(seed, 0, 0, 0);
  for (int64_t k = 0; k < count; ++k) {
    const glm::dvec2 p = point(rng.uniform2());
    const bool inside = p.x >= 0 && p.x < 1 && p.y >= 0 && p.y < 1;  // false for NaN
    const size_t cell = inside ? static_cast<size_t>(static_cast<int>(p.y * g.ny) * g.nx +
                                                     static_cast<int>(p.x * g.nx))
                               : g.cells();  // last entry: outside, expected 0
    observed[cell] += 1;
  }
  const std::vector<double> integrals = cell_integrals(density, g);
  for (int c = 0; c < g.cells(); ++c) expected[c] = integrals[c] * static_cast<double>(count);
  return from_counts(observed, expected);
}

// --- Spherical domain: x = phi / (2 pi), y = (1 - z) / 2, area preserving
// (Archimedes), so dw = 4 pi dx dy and an even ny puts a cell boundary on the
// horizon z = 0, where hemisphere pdfs jump. ---

inline glm::dvec2 sphere_to_square(const glm::vec3& d) {
  double phi = std::atan2(static_cast<double>(d.y), static_cast<double>(d.x));
  if (phi < 0) phi += 2 * std::numbers::pi;
  const double x = std::min(phi / (2 * std::numbers::pi), std::nextafter(1.0, 0.0));
  return {x, 0.5 * (1.0 - std::clamp(static_cast<double>(d.z), -1.0, 1.0))};
}

inline glm::vec3 square_to_sphere(glm::dvec2 p) {
  const double z = 1 - 2 * p.y, r = std::sqrt(std::max(0.0, 1 - z * z));
  const double phi = 2 * std::numbers::pi * p.x;
  return glm::vec3(glm::dvec3(r * std::cos(phi), r * std::sin(phi), z));
}

using DirectionPdf = std::function<double(const glm::vec3&)>;  // per steradian

inline Density sphere_density(const DirectionPdf& pdf) {
  return [pdf](glm::dvec2 p) { return 4 * std::numbers::pi * pdf(square_to_sphere(p)); };
}

inline Result test_spherical(const std::function<glm::vec3(glm::vec2)>& direction,
                             const DirectionPdf& pdf, Grid g = {}, int64_t count = 1'000'000,
                             uint64_t seed = 1) {
  return test_planar([&](glm::vec2 u) { return sphere_to_square(direction(u)); },
                     sphere_density(pdf), g, count, seed);
}

// --- Significance: Sidak over every chi-square test in the suite ---

// Each test file registers its chi-square tests at static initialization,
// which completes before any test runs, so every test sees the final count.
inline int& registered_tests() {
  static int count = 0;
  return count;
}
inline int register_tests(int count) {
  return registered_tests() += count;
}

// Per-test level such that all pass with probability 1 - alpha when every
// sampler is right: 1 - (1 - alpha)^(1/m).
inline double sidak_level(double alpha = 0.01) {
  return 1.0 - std::pow(1.0 - alpha, 1.0 / std::max(1, registered_tests()));
}

// gtest checks that also print the result, for the record.
inline void expect_accepted(const Result& r, const char* what) {
  std::printf("[chi2] %-30s %s (level %.2e)\n", what, r.describe().c_str(), sidak_level());
  EXPECT_GT(r.p_value, sidak_level()) << what << ": " << r.describe();
}

// For negative controls: a wrong pdf must be rejected at the same level.
inline void expect_rejected(const Result& r, const char* what) {
  std::printf("[chi2] %-30s %s (negative control)\n", what, r.describe().c_str());
  EXPECT_LT(r.p_value, sidak_level()) << what << ": " << r.describe();
}

}  // namespace dtracer::chi2
