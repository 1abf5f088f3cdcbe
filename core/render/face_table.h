// The scene's triangles as rows of floats, one 64-byte line a face, for the
// packet-wide hit (make_surface_hits, surface_simd.h): a hit reads its face's
// corners, normal, rounding scale, smooth flag, material and light with one
// row load per lane, instead of waiting on the face's vertex indices and then
// on its vertices, and gathering the rest from four more arrays. Built once per
// scene with the TraceScene.
#pragma once

#include <cstdint>
#include <vector>

#include "core/render/area_lights.h"
#include "core/scene/scene.h"

namespace dtracer {

class FaceTable {
 public:
  static constexpr int32_t kRowFloats = 16;
  // A face's row.
  static constexpr int32_t kCorners = 0;    // a, b, c: nine floats
  static constexpr int32_t kNormal = 9;     // the unit geometric normal: three floats
  static constexpr int32_t kOffset = 12;    // SurfaceHit::offset anywhere on the face
  static constexpr int32_t kSmooth = 13;    // 1: shade with the corners' normals; 0: flat
  static constexpr int32_t kMaterial = 14;  // the material index, as its int32 bits
  static constexpr int32_t kLight = 15;     // the area light, -1 none, as its int32 bits
  // A face's corner row, where some face is smooth or some material textured:
  // the corners' normals (zero on a flat face) and texture coordinates (zero
  // without them).
  static constexpr int32_t kCornerNormals = 0;  // nine floats
  static constexpr int32_t kTexcoords = 9;      // (s, t) of a, b, c: six floats

  FaceTable(const Scene& scene, const AreaLights& lights);

  const float* rows() const { return rows_.front().floats; }
  // Null where no face is smooth and no material textured.
  const float* corner_rows() const {
    return corner_rows_.empty() ? nullptr : corner_rows_.front().floats;
  }
  bool any_smooth() const { return any_smooth_; }

 private:
  struct alignas(64) Row {
    float floats[kRowFloats];
  };
  std::vector<Row> rows_, corner_rows_;  // rows_ has one row even for no face
  bool any_smooth_ = false;
};

}  // namespace dtracer
