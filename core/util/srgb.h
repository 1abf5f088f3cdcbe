// The sRGB transfer curve (IEC 61966-2-1), the one definition that the image
// files (through srgb8_code, the curve's 8-bit codes by table), the adaptive
// stop's 8-bit tolerance and the texture decoder share. The display's
// fragment shader applies the same curve on the GPU.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace dtracer {

// Linear [0, 1] -> encoded [0, 1].
inline float srgb_encode(float linear) {
  return linear <= 0.0031308f ? 12.92f * linear : 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

// Encoded [0, 1] -> linear [0, 1].
inline float srgb_decode(float encoded) {
  return encoded <= 0.04045f ? encoded / 12.92f : std::pow((encoded + 0.055f) / 1.055f, 2.4f);
}

// The linear value of each 8-bit sRGB code: what an 8-bit texture map's byte
// means. Built with the arithmetic of the float path that textures took
// before they were kept as bytes: OpenImageIO's byte to float, which is
// byte * (1/255) (not byte / 255: the two differ in the last bit for 126
// codes), then srgb_decode. So a map kept as bytes renders bit for bit as it
// did as floats (TextureLoader.EightBitTexelsDecodeExactlyAsTheFloatPathDid).
inline const std::array<float, 256> kSrgb8ToLinear = [] {
  std::array<float, 256> table{};
  for (int i = 0; i < 256; ++i) table[i] = srgb_decode(static_cast<float>(i) * (1.0f / 255.0f));
  return table;
}();

// The display mapping before the curve: clamp(L / range) to [0, 1]; NaN
// stays NaN (std::clamp passes it through) and encodes as code 0.
inline float display_fraction(float radiance, float range) {
  return std::clamp(radiance / range, 0.0f, 1.0f);
}

// The 8-bit code of a display fraction by the curve: the definition of the
// bytes the image files hold (lround(NaN) casts to 0).
inline uint8_t srgb8_by_curve(float fraction) {
  return static_cast<uint8_t>(std::lround(std::clamp(srgb_encode(fraction), 0.0f, 1.0f) * 255.0f));
}

// srgb8_by_curve's codes without a pow. The code is a monotone step function
// of the fraction, and non-negative floats order as their bit patterns, so
// threshold[k] (k >= 1) is the smallest float whose code is k, found once by
// bisection over the bits of [0, 1]. A fraction's top bits (bits >> 15) name
// a bucket so narrow (1/256 of an octave, under one code of the curve) that
// it holds at most one threshold: the code is the bucket's first code, plus
// one past that threshold. Equal to the curve at every float in [0, 1]
// (checked exhaustively: Srgb8Code.DISABLED_EqualsTheCurveAtEveryFloatInZeroOne).
class Srgb8Table {
 public:
  Srgb8Table() {
    threshold_.fill(std::numeric_limits<float>::infinity());  // [0] unused, [256] never reached
    for (int code = 1; code < 256; ++code) {
      uint32_t lo = 0, hi = std::bit_cast<uint32_t>(1.0f);  // srgb8_by_curve(1) = 255
      while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (srgb8_by_curve(std::bit_cast<float>(mid)) >= code) {
          hi = mid;
        } else {
          lo = mid + 1;
        }
      }
      threshold_[code] = std::bit_cast<float>(lo);
    }
    for (uint32_t bucket = 0; bucket < kBuckets; ++bucket) {
      const float first = std::bit_cast<float>(bucket << kBucketShift);
      const float last = std::bit_cast<float>(((bucket + 1) << kBucketShift) - 1);
      const auto reached = std::upper_bound(threshold_.begin() + 1, threshold_.end() - 1, first);
      first_code_[bucket] = static_cast<uint8_t>(reached - (threshold_.begin() + 1));
      if (first_code_[bucket] < 255 && threshold_[first_code_[bucket] + 2u] <= last) {
        throw std::logic_error("srgb8 table: two steps of the curve in one bucket");
      }
    }
  }

  uint8_t code(float fraction) const { return code_of_bits(clamped_bits(fraction)); }

  // The codes of clamp(L / range) for n values: code(display_fraction(L,
  // range)) each. In two passes over a run of values, so that the division
  // and the clamp of the first vectorize and only the table reads of the
  // second stay scalar: about half the time of code() value by value
  // (BM_DisplayRgb8Whitted640x480, docs/performance.md).
  void display_codes(const float* radiance, size_t n, float range, uint8_t* out) const {
    constexpr size_t kRun = 256;
    uint32_t bits[kRun];
    for (size_t start = 0; start < n; start += kRun) {
      const size_t count = std::min(kRun, n - start);
      for (size_t i = 0; i < count; ++i) bits[i] = clamped_bits(radiance[start + i] / range);
      for (size_t i = 0; i < count; ++i) out[start + i] = code_of_bits(bits[i]);
    }
  }
  const std::array<float, 257>& thresholds() const { return threshold_; }

 private:
  // The fraction clamped to [0, 1] as its bits, without branches: a negative
  // float (-0 too) is a negative int32, so the clamps are integer ones; NaN
  // goes to 0, as lround(NaN) casts to 0.
  static uint32_t clamped_bits(float fraction) {
    int32_t bits = std::bit_cast<int32_t>(fraction);
    bits = fraction == fraction ? bits : 0;
    bits = bits > 0 ? bits : 0;
    bits = bits < kOneBits ? bits : kOneBits;
    return static_cast<uint32_t>(bits);
  }
  // The bits of a fraction in [0, 1]; 1 is the last bucket's, whose first code is 255.
  uint8_t code_of_bits(uint32_t bits) const {
    const uint8_t first = first_code_[bits >> kBucketShift];
    return first + (std::bit_cast<float>(bits) >= threshold_[first + 1u] ? 1 : 0);
  }

  static constexpr int32_t kOneBits = std::bit_cast<int32_t>(1.0f);
  static constexpr int kBucketShift = 15;
  static constexpr uint32_t kBuckets = (std::bit_cast<uint32_t>(1.0f) >> kBucketShift) + 1;
  std::array<float, 257> threshold_;
  std::array<uint8_t, kBuckets> first_code_;
};

inline const Srgb8Table& srgb8_table() {
  static const Srgb8Table table;
  return table;
}

inline uint8_t srgb8_code(float fraction) {
  return srgb8_table().code(fraction);
}

}  // namespace dtracer
