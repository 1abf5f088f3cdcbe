// Diffuse texture maps modulate kd (both algorithms). Only materials that
// name a map look one up: a scene without textures pays one branch.
#pragma once

#include <cstddef>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/scene/scene.h"

namespace dtracer {

// Where a bilinear, repeating look-up at `uv` reads: texel centres at
// half-integers, v = 0 at the image's bottom row (3DS/OpenGL convention).
// `texel` holds the index of the first channel of the top left, top right,
// bottom left and bottom right texels (into srgb8 or rgb); tx and ty weigh
// the right and the bottom ones. A non-finite uv reads nothing (`finite`
// false) and looks up white, so no NaN reaches kd.
struct TexelFootprint {
  size_t texel[4] = {};
  float tx = 0.0f, ty = 0.0f;
  bool finite = false;
};
TexelFootprint texel_footprint(const Texture& texture, glm::vec2 uv);

// The look-up at `uv`: one lane of sample_textures (texture_simd.h).
glm::vec3 sample_texture(const Texture& texture, glm::vec2 uv);

}  // namespace dtracer
