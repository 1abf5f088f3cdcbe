#include "core/render/surface.h"

#include "core/render/surface_simd.h"

namespace dtracer {

SurfaceHit make_surface_hit(const FaceTable& faces, uint32_t face, float u, float v,
                            const glm::vec3& ray_direction) {
  using namespace simd;
  const SurfaceHitsLanes h =
      make_surface_hits(faces, hn::Set(DI(), static_cast<int32_t>(face)), splat(u), splat(v),
                        splat(ray_direction), all_lanes());
  SurfaceHit hit;
  hit.point = lane(h.point, 0);
  hit.geometric_normal = lane(h.geometric_normal, 0);
  hit.side = lane(h.side, 0);
  hit.normal = lane(h.normal, 0);
  hit.offset = lane(h.offset, 0);
  bool front[kLanes];
  store_mask(h.front_side, front);
  hit.front_side = front[0];
  hit.face = face;
  hit.u = u;
  hit.v = v;
  return hit;
}

}  // namespace dtracer
