#include "core/render/material_table.h"

namespace dtracer {

MaterialTable::MaterialTable(const Scene& scene) {
  rows_.reserve(scene.materials.size() * kRowFloats);
  for (const Material& m : scene.materials) {
    const float row[kRowFloats] = {m.diffuse.x,
                                   m.diffuse.y,
                                   m.diffuse.z,
                                   m.specular.x,
                                   m.specular.y,
                                   m.specular.z,
                                   m.exponent,
                                   m.reflection,
                                   m.refraction,
                                   m.ior,
                                   static_cast<float>(m.texture),
                                   0.0f};
    rows_.insert(rows_.end(), row, row + kRowFloats);
    any_textured_ |= m.texture >= 0;
    any_refractive_ |= m.refraction != 0.0f;
  }
}

}  // namespace dtracer
