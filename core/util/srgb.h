// The sRGB transfer curve (IEC 61966-2-1), the one definition that the image
// files, the adaptive stop's 8-bit tolerance and the texture decoder share.
// The display's fragment shader applies the same curve on the GPU.
#pragma once

#include <algorithm>
#include <cmath>

namespace dtracer {

// Linear [0, 1] -> encoded [0, 1].
inline float srgb_encode(float linear) {
  return linear <= 0.0031308f ? 12.92f * linear : 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

// Encoded [0, 1] -> linear [0, 1].
inline float srgb_decode(float encoded) {
  return encoded <= 0.04045f ? encoded / 12.92f : std::pow((encoded + 0.055f) / 1.055f, 2.4f);
}

// The display mapping before the curve: clamp(L / range) to [0, 1]; NaN gives 0.
inline float display_fraction(float radiance, float range) {
  return std::clamp(radiance / range, 0.0f, 1.0f);
}

}  // namespace dtracer
