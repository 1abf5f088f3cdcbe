// The sRGB transfer curve (IEC 61966-2-1), the one definition that the image
// files, the adaptive stop's 8-bit tolerance and the texture decoder share.
// The display's fragment shader applies the same curve on the GPU.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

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

// The display mapping before the curve: clamp(L / range) to [0, 1]; NaN gives 0.
inline float display_fraction(float radiance, float range) {
  return std::clamp(radiance / range, 0.0f, 1.0f);
}

}  // namespace dtracer
