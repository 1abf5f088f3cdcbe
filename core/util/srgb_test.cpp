#include "core/util/srgb.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace dtracer {
namespace {

float next_up(float f) {
  return std::nextafter(f, std::numeric_limits<float>::infinity());
}
float next_down(float f) {
  return std::nextafter(f, -std::numeric_limits<float>::infinity());
}

TEST(Srgb8Code, ThresholdsAreWhereTheCurveStepsUp) {
  const std::array<float, 257>& t = srgb8_table().thresholds();
  for (int code = 1; code < 256; ++code) {
    ASSERT_GT(t[code], code == 1 ? 0.0f : t[code - 1]) << code;
    EXPECT_EQ(srgb8_by_curve(t[code]), code) << code;
    EXPECT_EQ(srgb8_by_curve(next_down(t[code])), code - 1) << code;
  }
}

// At each threshold and the floats around it, where a table off by one
// float would show, and at a random sample of [0, 1].
TEST(Srgb8Code, EqualsTheCurveAtTheStepsAndARandomSample) {
  const std::array<float, 257>& t = srgb8_table().thresholds();
  for (int code = 1; code < 256; ++code) {
    float f = t[code];
    for (int i = 0; i < 3; ++i) f = next_down(f);
    for (int i = 0; i < 7; ++i, f = next_up(f)) {
      ASSERT_EQ(srgb8_code(f), srgb8_by_curve(f)) << "code " << code << " fraction " << f;
    }
  }
  std::mt19937 rng(7);
  std::uniform_int_distribution<uint32_t> bits(0, std::bit_cast<uint32_t>(1.0f));
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (int i = 0; i < 200000; ++i) {
    const float f = i % 2 ? std::bit_cast<float>(bits(rng)) : uniform(rng);
    ASSERT_EQ(srgb8_code(f), srgb8_by_curve(f)) << f;
  }
  for (const float f : {0.0f, -0.0f, 1.0f, 0.0031308f, std::numeric_limits<float>::denorm_min()}) {
    EXPECT_EQ(srgb8_code(f), srgb8_by_curve(f)) << f;
  }
}

TEST(Srgb8Code, NanEncodesAsZeroAsTheCurveDoes) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(srgb8_by_curve(display_fraction(nan, 1.0f)), 0);
  EXPECT_EQ(srgb8_code(display_fraction(nan, 1.0f)), 0);
  EXPECT_EQ(srgb8_code(display_fraction(std::numeric_limits<float>::infinity(), 1.0f)), 255);
  EXPECT_EQ(srgb8_code(display_fraction(-1.0f, 1.0f)), 0);
}

// The batch form against the curve value by value, over radiances of every
// kind (negative, -0, NaN, infinite, above the range) and ranges that make
// the division inexact, in runs that do not fill display_codes' last one.
TEST(Srgb8Code, DisplayCodesEqualTheCurveValueByValue) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<uint32_t> any_bits;
  std::uniform_real_distribution<float> radiance(-0.5f, 6.0f);
  std::vector<float> values = {0.0f,
                               -0.0f,
                               1.0f,
                               std::numeric_limits<float>::infinity(),
                               -std::numeric_limits<float>::infinity(),
                               std::numeric_limits<float>::quiet_NaN(),
                               -std::numeric_limits<float>::quiet_NaN()};
  for (const float t : srgb8_table().thresholds()) {
    if (std::isfinite(t)) values.insert(values.end(), {next_down(t), t, next_up(t)});
  }
  while (values.size() < 1000) {
    values.push_back(values.size() % 3 ? radiance(rng) : std::bit_cast<float>(any_bits(rng)));
  }
  for (const float range : {1.0f, 0.37f, 4.0f, 2.9e-3f}) {
    std::vector<uint8_t> codes(values.size(), 77);
    srgb8_table().display_codes(values.data(), values.size(), range, codes.data());
    for (size_t i = 0; i < values.size(); ++i) {
      ASSERT_EQ(codes[i], srgb8_by_curve(display_fraction(values[i], range)))
          << "radiance " << values[i] << " range " << range;
    }
  }
}

// Every float in [0, 1] (about 1.07e9 of them; tens of seconds), so off by
// default: run with --gtest_also_run_disabled_tests after changing the curve.
TEST(Srgb8Code, DISABLED_EqualsTheCurveAtEveryFloatInZeroOne) {
  uint64_t mismatches = 0;
  for (uint32_t b = 0; b <= std::bit_cast<uint32_t>(1.0f); ++b) {
    const float f = std::bit_cast<float>(b);
    if (srgb8_code(f) != srgb8_by_curve(f) && ++mismatches <= 10) ADD_FAILURE() << "fraction " << f;
  }
  EXPECT_EQ(mismatches, 0u);
}

}  // namespace
}  // namespace dtracer
