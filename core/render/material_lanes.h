// A hit's material for the lanes of a packet at once, read from the
// MaterialTable by each face's material index: what both integrators shade
// with. A feature no material of the scene has costs no load (textures,
// refraction). Only for translation units built for the kernel's target.
#pragma once

#include <cstdint>

#include "core/render/face_table.h"
#include "core/render/material_table.h"
#include "core/render/surface.h"
#include "core/render/texture_simd.h"
#include "core/sampling/simd.h"
#include "core/scene/scene.h"

namespace dtracer {

struct MaterialLanes {
  simd::V3 kd, ks;  // kd with its texel where the material has a map
  simd::Floats exponent, reflection, refraction;
  simd::Floats ior;  // 1 where nothing refracts
};

// The materials `material` (SurfaceHitsLanes::material) of faces `face` hit at
// barycentrics (u, v), on `lanes`; the other lanes get black,
// non-reflecting, non-refracting rows (they may hold any valid index).
inline MaterialLanes gather_materials(const Scene& scene, const MaterialTable& table,
                                      const FaceTable& faces, simd::Ints face, simd::Ints material,
                                      simd::Floats u, simd::Floats v, simd::Mask lanes) {
  using namespace simd;
  const Ints row = hn::Mul(material, hn::Set(DI(), MaterialTable::kRowFloats));
  // Each lane's row read as columns: the first eight floats always, the
  // rest only where some material refracts or has a map.
  Floats columns[MaterialTable::kRowFloats];
  load_columns<2>(table.rows(), row, 0, columns);
  if (table.any_refractive() || table.any_textured()) {
    load_columns<1>(table.rows(), row, 8, columns + 8);
  }
  const auto column = [&](int32_t offset) { return select_zero(lanes, columns[offset]); };
  MaterialLanes m;
  m.kd = {column(MaterialTable::kDiffuse), column(MaterialTable::kDiffuse + 1),
          column(MaterialTable::kDiffuse + 2)};
  m.ks = {column(MaterialTable::kSpecular), column(MaterialTable::kSpecular + 1),
          column(MaterialTable::kSpecular + 2)};
  m.exponent = column(MaterialTable::kExponent);
  m.reflection = column(MaterialTable::kReflection);
  m.refraction = table.any_refractive() ? column(MaterialTable::kRefraction) : zero();
  m.ior = table.any_refractive() ? select(lanes, column(MaterialTable::kIor), splat(1.0f))
                                 : splat(1.0f);
  if (!table.any_textured()) return m;
  const Mask textured = hn::And(lanes, hn::Ge(column(MaterialTable::kTexture), zero()));
  if (!simd::any(textured) || faces.corner_rows() == nullptr) return m;
  // The texture coordinates interpolated as make_surface_hits interpolates
  // the point, then each textured lane's map (sample_textures).
  const Ints f = hn::IfThenElseZero(hn::RebindMask(DI(), textured), face);
  Floats corner[8];  // floats 8 to 15 of each lane's corner row
  load_columns<2>(faces.corner_rows(), hn::Mul(f, hn::Set(DI(), FaceTable::kRowFloats)), 8, corner);
  const auto st = [&](int c, int k) { return corner[FaceTable::kTexcoords - 8 + 2 * c + k]; };
  const Floats w = splat(1.0f) - u - v;
  bool looks_up[kLanes];
  store_mask(textured, looks_up);
  alignas(simd::kVectorBytes) int32_t materials[kLanes];
  hn::Store(material, DI(), materials);
  const Texture* maps[kLanes] = {};
  for (int lane = 0; lane < kLanes; ++lane) {
    if (looks_up[lane])
      maps[lane] = &scene.textures[scene.materials[static_cast<size_t>(materials[lane])].texture];
  }
  m.kd = m.kd * sample_textures(maps, st(0, 0) * w + st(1, 0) * u + st(2, 0) * v,
                                st(0, 1) * w + st(1, 1) * u + st(2, 1) * v, textured);
  return m;
}

}  // namespace dtracer
