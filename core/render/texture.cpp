#include "core/render/texture.h"

#include <algorithm>

#include "core/util/srgb.h"

namespace dtracer {
namespace {

// Wraps a texel index into [0, size).
uint32_t wrap(int64_t i, uint32_t size) {
  const int64_t m = i % static_cast<int64_t>(size);
  return static_cast<uint32_t>(m < 0 ? m + size : m);
}

glm::vec3 texel(const Texture& t, uint32_t x, uint32_t y) {
  const size_t i = (size_t{y} * t.width + x) * 3;
  if (t.is_8bit()) {
    return {kSrgb8ToLinear[t.srgb8[i]], kSrgb8ToLinear[t.srgb8[i + 1]],
            kSrgb8ToLinear[t.srgb8[i + 2]]};
  }
  return {t.rgb[i], t.rgb[i + 1], t.rgb[i + 2]};
}

}  // namespace

glm::vec3 sample_texture(const Texture& texture, glm::vec2 uv) {
  if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) return glm::vec3(1.0f);
  // Rows are stored from the top; v grows upwards.
  const float x = uv.x * static_cast<float>(texture.width) - 0.5f;
  const float y = (1.0f - uv.y) * static_cast<float>(texture.height) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float tx = x - fx, ty = y - fy;
  const int64_t x0 = static_cast<int64_t>(fx), y0 = static_cast<int64_t>(fy);
  const uint32_t xa = wrap(x0, texture.width), xb = wrap(x0 + 1, texture.width);
  const uint32_t ya = wrap(y0, texture.height), yb = wrap(y0 + 1, texture.height);
  const glm::vec3 top = texel(texture, xa, ya) * (1.0f - tx) + texel(texture, xb, ya) * tx;
  const glm::vec3 bottom = texel(texture, xa, yb) * (1.0f - tx) + texel(texture, xb, yb) * tx;
  return top * (1.0f - ty) + bottom * ty;
}

}  // namespace dtracer
