// Diffuse texture maps modulate kd (both algorithms). Only materials that
// name a map look one up: a scene without textures pays one branch.
#pragma once

#include <cmath>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/render/surface.h"
#include "core/scene/scene.h"

namespace dtracer {

// Bilinear, repeating lookup; texel centres at half-integers, v = 0 at the
// image's bottom row (3DS/OpenGL convention).
glm::vec3 sample_texture(const Texture& texture, glm::vec2 uv);

inline glm::vec3 diffuse_at(const Scene& scene, const Material& material, const SurfaceHit& hit) {
  if (material.texture < 0) return material.diffuse;
  const glm::uvec3 f = scene.faces[hit.face];
  const glm::vec2 uv = scene.texcoords[f.x] * (1.0f - hit.u - hit.v) + scene.texcoords[f.y] * hit.u +
                       scene.texcoords[f.z] * hit.v;
  return material.diffuse * sample_texture(scene.textures[material.texture], uv);
}

}  // namespace dtracer
