// AreaLights::sample for a packet's lanes at once, each lane on its own light:
// the one implementation (AreaLights::sample runs it on one lane). Only for
// translation units built for the kernel's target (core/render).
#pragma once

#include "core/render/area_lights.h"
#include "core/render/surface.h"
#include "core/sampling/discrete_cdf_simd.h"
#include "core/sampling/simd.h"
#include "core/sampling/warps_simd.h"

namespace dtracer {

// LightPoint for a packet's lanes, with the area of each lane's light.
struct LightPointsLanes {
  simd::V3 point, normal, radiance;
  simd::Floats offset, area;
};

// A uniform point on light[i] for each lane: ux picks the triangle by area
// and, rescaled, places the point with uy. Every lane gets a point (a lane
// that needs none can pass light 0).
inline LightPointsLanes sample_area_lights(const AreaLights::Tables& tables, simd::Ints light,
                                           simd::Floats ux, simd::Floats uy) {
  using namespace simd;
  const DI di;
  const CdfSampleLanes pick = sample_cdf(tables.by_area, light, ux);
  const Ints slot = lookup(tables.first_slot, light) + pick.index;
  // Each lane's slot, its sixteen floats read as columns.
  Floats field[AreaLights::kSlotFloats];
  load_columns<AreaLights::kSlotFloats / 4>(tables.slots,
                                            slot * hn::Set(di, AreaLights::kSlotFloats), 0, field);
  const auto field3 = [&](int k) { return V3{field[k], field[k + 1], field[k + 2]}; };
  const V3 bary = sample_uniform_triangle(pick.remapped_u, uy);
  LightPointsLanes out;
  out.point = field3(0) * bary.x + field3(3) * bary.y + field3(6) * bary.z;
  out.normal = field3(9);
  out.radiance = field3(12);
  out.offset = field[15];
  out.area = lookup(tables.area, light);
  return out;
}

// A light's area density 1 / area as seen from a point at squared distance
// `distance2`, the light's surface at `cos_light` to the line between: the
// density in solid angle, d^2 / (A cos).
inline simd::Floats solid_angle_pdf(simd::Floats distance2, simd::Floats area,
                                    simd::Floats cos_light) {
  return distance2 / (area * cos_light);
}

// Where a shadow ray (origin + t * to_light, t = 1 at the light point, at
// `distance`) must end to stop short of the light's own triangle: the
// sampled point is rounded by about `offset` (LightPoint), and what counts is
// the distance from the light's plane, which shrinks with the cosine at the
// light. Seen edge-on, a fixed fraction of the length would end on the far
// side of the plane.
inline simd::Floats shadow_ray_end(simd::Floats distance, simd::Floats offset,
                                   simd::Floats cos_light) {
  using namespace simd;
  const Floats margin = splat(4.0f) * offset / (distance * max(cos_light, splat(1e-6f)));
  return max(zero(), min(splat(kShadowRayEnd), splat(1.0f) - margin));
}

}  // namespace dtracer
