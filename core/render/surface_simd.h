// make_surface_hit (surface.h) for the eight lanes of a traced packet at once:
// the one implementation (make_surface_hit runs it on one lane). The
// triangles' indices, vertices and normals are read row by row from the
// scene's flat arrays (load_rows3, simd.h). Only for translation units built for the
// kernel's target.
#pragma once

#include "core/render/surface.h"
#include "core/sampling/simd.h"

namespace dtracer {

struct SurfaceHits8 {
  simd::V3 point, geometric_normal, side, normal;
  simd::F8 offset;
  simd::M8 front_side;
};

namespace surface_detail {

// Row `index` of a table of glm::vec3 (or glm::uvec3) for each lane.
template <class Vec3>
inline simd::V3 rows3(const Vec3* base, simd::I8 index) {
  using namespace simd;
  return load_rows3(reinterpret_cast<const float*>(base), hn::Mul(index, hn::Set(DI(), 3)));
}

inline simd::F8 max_abs_component(const simd::V3& v) {
  using namespace simd;
  return max(max(abs(v.x), abs(v.y)), abs(v.z));
}

}  // namespace surface_detail

// Lanes in `lanes` get their hit; the others are computed on face 0 and
// mean nothing.
inline SurfaceHits8 make_surface_hits(const Scene& scene, const uint32_t* face, simd::F8 u,
                                      simd::F8 v, const simd::V3& ray_direction, simd::M8 lanes) {
  using namespace simd;
  using surface_detail::max_abs_component;
  using surface_detail::rows3;
  const I8 f = hn::IfThenElseZero(hn::RebindMask(DI(), lanes),
                                  hn::LoadU(DI(), reinterpret_cast<const int32_t*>(face)));
  const V3 corners = rows3(scene.faces.data(), f);
  const I8 ia = hn::BitCast(DI(), corners.x);
  const I8 ib = hn::BitCast(DI(), corners.y);
  const I8 ic = hn::BitCast(DI(), corners.z);
  const V3 a = rows3(scene.vertices.data(), ia);
  const V3 b = rows3(scene.vertices.data(), ib);
  const V3 c = rows3(scene.vertices.data(), ic);
  const F8 w = splat(1.0f) - u - v;
  SurfaceHits8 hit;
  hit.point = a * w + b * u + c * v;
  hit.offset = splat(kRelativeOffset) *
               max(max(max_abs_component(a), max_abs_component(b)), max_abs_component(c));
  hit.geometric_normal = rows3(scene.face_normals.data(), f);
  hit.front_side = hn::Lt(dot(ray_direction, hit.geometric_normal), zero());
  const V3 facing = select(hit.front_side, hit.geometric_normal, -hit.geometric_normal);
  hit.side = facing;
  hit.normal = facing;
  if (scene.face_smooth.empty()) return hit;
  bool smooth[kLanes];
  store_mask(lanes, smooth);
  bool any_smooth = false;
  for (int i = 0; i < kLanes; ++i)
    any_smooth |= smooth[i] = smooth[i] && scene.face_smooth[face[i]] != 0;
  if (!any_smooth) return hit;
  const V3 interpolated = rows3(scene.vertex_normals.data(), ia) * w +
                          rows3(scene.vertex_normals.data(), ib) * u +
                          rows3(scene.vertex_normals.data(), ic) * v;
  const F8 length = sqrt(dot(interpolated, interpolated));
  const V3 shading = interpolated / length;
  const V3 turned = select(hn::Lt(dot(shading, facing), zero()), -shading, shading);
  hit.normal = select(hn::And(load_mask(smooth), hn::Gt(length, zero())), turned, facing);
  return hit;
}

// Snell's law about `normal` (unit, on the incoming side) with eta = n_from /
// n_to: the refracted direction, on the lanes that do not reflect totally.
struct Refraction8 {
  simd::V3 direction;
  simd::M8 refracts;
};

inline Refraction8 refraction(const simd::V3& direction, const simd::V3& normal, simd::F8 eta) {
  using namespace simd;
  const F8 cos_i = -dot(direction, normal);
  const F8 sin2_t = eta * eta * max(zero(), splat(1.0f) - cos_i * cos_i);
  return {normalize(eta * direction + (eta * cos_i - sqrt(splat(1.0f) - sin2_t)) * normal),
          hn::Lt(sin2_t, splat(1.0f))};
}

}  // namespace dtracer
