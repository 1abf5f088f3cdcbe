#include "core/render/texture.h"

#include <cmath>

#include "core/render/texture_simd.h"

namespace dtracer {
namespace {

// Wraps a texel index into [0, size).
uint32_t wrap(int64_t i, uint32_t size) {
  const int64_t m = i % static_cast<int64_t>(size);
  return static_cast<uint32_t>(m < 0 ? m + size : m);
}

}  // namespace

TexelFootprint texel_footprint(const Texture& texture, glm::vec2 uv) {
  TexelFootprint at;
  if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) return at;
  // Rows are stored from the top; v grows upwards.
  const float x = uv.x * static_cast<float>(texture.width) - 0.5f;
  const float y = (1.0f - uv.y) * static_cast<float>(texture.height) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  at.tx = x - fx;
  at.ty = y - fy;
  const int64_t x0 = static_cast<int64_t>(fx), y0 = static_cast<int64_t>(fy);
  const uint32_t xa = wrap(x0, texture.width), xb = wrap(x0 + 1, texture.width);
  const uint32_t ya = wrap(y0, texture.height), yb = wrap(y0 + 1, texture.height);
  const auto index = [&](uint32_t tx, uint32_t ty) {
    return (size_t{ty} * texture.width + tx) * 3;
  };
  at.texel[0] = index(xa, ya);
  at.texel[1] = index(xb, ya);
  at.texel[2] = index(xa, yb);
  at.texel[3] = index(xb, yb);
  at.finite = true;
  return at;
}

glm::vec3 sample_texture(const Texture& texture, glm::vec2 uv) {
  const Texture* maps[simd::kLanes] = {&texture};
  return simd::lane(
      sample_textures(maps, simd::splat(uv.x), simd::splat(uv.y), simd::hn::FirstN(simd::DF(), 1)),
      0);
}

}  // namespace dtracer
