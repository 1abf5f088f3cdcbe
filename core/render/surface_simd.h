// make_surface_hit (surface.h) for the lanes of a traced packet at once:
// the one implementation (make_surface_hit runs it on one lane). The
// triangles are read from the FaceTable (face_table.h), a row per lane. Only
// for translation units built for the kernel's target.
#pragma once

#include "core/render/face_table.h"
#include "core/render/surface.h"
#include "core/sampling/simd.h"

namespace dtracer {

struct SurfaceHitsLanes {
  simd::V3 point, geometric_normal, side, normal;
  simd::Floats offset;
  simd::Mask front_side;
  simd::Ints material, light;  // the face's (FaceTable); light -1 where none
};

// Lanes in `lanes` get the hit on face[lane]; the others are computed on
// face 0 and mean nothing. Each lane's face row is read as columns
// (load_columns, simd.h), its corner row too where the face is smooth.
inline SurfaceHitsLanes make_surface_hits(const FaceTable& faces, simd::Ints face, simd::Floats u,
                                          simd::Floats v, const simd::V3& ray_direction,
                                          simd::Mask lanes) {
  using namespace simd;
  using F = FaceTable;
  const Ints f = hn::IfThenElseZero(hn::RebindMask(DI(), lanes), face);
  const Ints row = hn::Mul(f, hn::Set(DI(), F::kRowFloats));
  Floats column[F::kRowFloats];
  load_columns<F::kRowFloats / 4>(faces.rows(), row, 0, column);
  const auto column3 = [&](int32_t first) {
    return V3{column[first], column[first + 1], column[first + 2]};
  };
  const Floats w = splat(1.0f) - u - v;
  SurfaceHitsLanes hit;
  hit.point =
      column3(F::kCorners) * w + column3(F::kCorners + 3) * u + column3(F::kCorners + 6) * v;
  hit.offset = column[F::kOffset];
  hit.geometric_normal = column3(F::kNormal);
  hit.material = hn::BitCast(DI(), column[F::kMaterial]);
  hit.light = hn::BitCast(DI(), column[F::kLight]);
  hit.front_side = hn::Lt(dot(ray_direction, hit.geometric_normal), zero());
  const V3 facing = select(hit.front_side, hit.geometric_normal, -hit.geometric_normal);
  hit.side = facing;
  hit.normal = facing;
  if (!faces.any_smooth()) return hit;
  const Mask smooth = hn::And(lanes, hn::Gt(column[F::kSmooth], zero()));
  if (!simd::any(smooth)) return hit;
  Floats corner[12];
  load_columns<3>(faces.corner_rows(), row, F::kCornerNormals, corner);
  const auto corner3 = [&](int32_t first) {
    return V3{corner[first], corner[first + 1], corner[first + 2]};
  };
  const V3 interpolated = corner3(0) * w + corner3(3) * u + corner3(6) * v;
  const Floats length = sqrt(dot(interpolated, interpolated));
  const V3 shading = interpolated / length;
  const V3 turned = select(hn::Lt(dot(shading, facing), zero()), -shading, shading);
  hit.normal = select(hn::And(smooth, hn::Gt(length, zero())), turned, facing);
  return hit;
}

// Snell's law about `normal` (unit, on the incoming side) with eta = n_from /
// n_to: the refracted direction, on the lanes that do not reflect totally.
struct RefractionLanes {
  simd::V3 direction;
  simd::Mask refracts;
};

inline RefractionLanes refraction(const simd::V3& direction, const simd::V3& normal,
                                  simd::Floats eta) {
  using namespace simd;
  const Floats cos_i = -dot(direction, normal);
  const Floats sin2_t = eta * eta * max(zero(), splat(1.0f) - cos_i * cos_i);
  return {normalize(eta * direction + (eta * cos_i - sqrt(splat(1.0f) - sin2_t)) * normal),
          hn::Lt(sin2_t, splat(1.0f))};
}

}  // namespace dtracer
