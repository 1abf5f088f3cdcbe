#include "core/render/whitted.h"

#include <cassert>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/render/phong_simd.h"
#include "core/render/ray_packet.h"
#include "core/render/surface_simd.h"
#include "core/render/texture.h"

namespace dtracer {

WhittedIntegrator::WhittedIntegrator(const Scene& scene, const TraceScene& trace, uint32_t depth,
                                     TraceStats& stats)
    : scene_(scene), trace_(trace), depth_limit_(depth), stats_(stats), stack_(size_t{depth} + 2) {}

void WhittedIntegrator::push(const WhittedRayPacket& rays) {
  if (stack_size_ == stack_.size()) throw std::logic_error("Whitted ray stack overflow");
  stack_[stack_size_++] = rays;
}

void WhittedIntegrator::trace(const CameraPacket& camera, PacketRadiance& radiance) {
  WhittedRayPacket primary;
  for (int lane = 0; lane < camera.count; ++lane) {
    primary.add(camera.origin, camera.direction[lane], glm::vec3(1.0f), lane);
  }
  push(primary);
  while (stack_size_ > 0) {
    const WhittedRayPacket rays = stack_[--stack_size_];
    trace_packet(rays, radiance);
  }
}

void WhittedIntegrator::trace_packet(const WhittedRayPacket& rays, PacketRadiance& radiance) {
  RayPacket8 packet;
  for (int lane = 0; lane < rays.count; ++lane) {
    packet.set(lane, rays.origin[lane], rays.direction[lane]);
  }
  packet.intersect(trace_.handle(), rays.depth == 0, stats_);

  // The hits, reconstructed in eight lanes at once.
  alignas(32) uint32_t face[kPacketWidth];
  alignas(32) float u[kPacketWidth], v[kPacketWidth];
  glm::vec3 directions[kPacketWidth];
  bool landed[kPacketWidth];
  for (int lane = 0; lane < kPacketWidth; ++lane) {
    landed[lane] = lane < rays.count && packet.hit(lane);
    face[lane] = landed[lane] ? packet.face(lane) : 0;
    u[lane] = landed[lane] ? packet.u(lane) : 0.0f;
    v[lane] = landed[lane] ? packet.v(lane) : 0.0f;
    directions[lane] = landed[lane] ? rays.direction[lane] : glm::vec3(0.0f);
  }
  const simd::V3 ray_directions = simd::load3(directions);
  const SurfaceHits8 h =
      make_surface_hits(scene_, face, simd::hn::Load(simd::DF(), u), simd::hn::Load(simd::DF(), v),
                        ray_directions, simd::load_mask(landed));
  glm::vec3 points[kPacketWidth], sides[kPacketWidth], normals[kPacketWidth];
  alignas(32) float offsets[kPacketWidth];
  bool fronts[kPacketWidth];
  simd::store3(h.point, points);
  simd::store3(h.side, sides);
  simd::store3(h.normal, normals);
  simd::hn::Store(h.offset, simd::DF(), offsets);
  simd::store_mask(h.front_side, fronts);

  SurfaceHit hits[kPacketWidth];
  glm::vec3 phong_weight[kPacketWidth];
  PhongParams phong[kPacketWidth];
  bool lit[kPacketWidth] = {};
  WhittedRayPacket mirror, refracted;
  mirror.depth = refracted.depth = rays.depth + 1;
  for (int lane = 0; lane < rays.count; ++lane) {
    if (!landed[lane]) continue;
    const glm::vec3& d = rays.direction[lane];
    SurfaceHit& hit = hits[lane];
    hit.point = points[lane];
    hit.side = sides[lane];
    hit.normal = normals[lane];
    hit.offset = offsets[lane];
    hit.front_side = fronts[lane];
    hit.face = face[lane];
    hit.u = u[lane];
    hit.v = v[lane];
    const Material& m = scene_.materials[scene_.face_materials[hit.face]];
    phong_weight[lane] = rays.weight[lane] * (1.0f - m.reflection - m.refraction);
    phong[lane] = {diffuse_at(scene_, m, hit), m.specular, m.exponent};
    lit[lane] =
        !is_black(phong_weight[lane]) && !(is_black(phong[lane].kd) && is_black(m.specular));
    if (rays.depth >= depth_limit_) continue;

    glm::vec3 mirror_weight = rays.weight[lane] * m.reflection;
    if (m.refraction > 0.0f) {
      const float eta = hit.front_side ? 1.0f / m.ior : m.ior;
      glm::vec3 t;
      if (refract(d, hit.normal, eta, t)) {
        refracted.add(offset_origin(hit, -hit.side), t, rays.weight[lane] * m.refraction,
                      rays.sample_lane[lane]);
      } else {
        mirror_weight += rays.weight[lane] * m.refraction;  // total internal reflection
      }
    }
    if (!is_black(mirror_weight)) {
      mirror.add(offset_origin(hit, hit.side), reflect(d, hit.normal), mirror_weight,
                 rays.sample_lane[lane]);
    }
  }

  if (refracted.count > 0) push(refracted);
  if (mirror.count > 0) push(mirror);

  // Direct term: one shadow packet per point light, shaded in eight lanes at
  // once on the hits as reconstructed.
  using namespace simd;
  const M8 shaded = load_mask(lit);
  if (scene_.lights.empty() || !simd::any(shaded)) return;
  glm::vec3 kd[kPacketWidth], ks[kPacketWidth], weight[kPacketWidth];
  alignas(32) float exponent[kPacketWidth];
  for (int lane = 0; lane < kPacketWidth; ++lane) {
    const bool on = lane < rays.count && lit[lane];
    kd[lane] = on ? phong[lane].kd : glm::vec3(0.0f);
    ks[lane] = on ? phong[lane].ks : glm::vec3(0.0f);
    exponent[lane] = on ? phong[lane].exponent : 0.0f;
    weight[lane] = on ? phong_weight[lane] : glm::vec3(0.0f);
  }
  const V3 n = h.normal, wo = -ray_directions, w = load3(weight);
  const V3 origin = h.point + h.side * h.offset;
  const PhongParams8 params{load3(kd), load3(ks), hn::Load(DF(), exponent)};
  glm::vec3 origins[kPacketWidth];
  store3(origin, origins);
  for (const PointLight& light : scene_.lights) {
    const V3 to_light = splat(light.position) - origin;
    bool toward[kPacketWidth];
    store_mask(hn::And(shaded, hn::Gt(dot(to_light, n), zero())), toward);
    glm::vec3 to_lights[kPacketWidth];
    store3(to_light, to_lights);
    RayPacket8 shadow;
    for (int lane = 0; lane < rays.count; ++lane) {
      if (toward[lane]) shadow.set(lane, origins[lane], to_lights[lane], kShadowRayEnd);
    }
    if (!shadow.any()) continue;
    shadow.occluded(trace_.handle(), rays.depth == 0, stats_);
    const F8 distance2 = dot(to_light, to_light);
    const V3 wi = to_light / sqrt(distance2);
    const F8 cos_theta = dot(wi, n);
    const PhongLobes8 f = phong_lobes(params, n, wi, wo);
    glm::vec3 add[kPacketWidth];
    store3(w * (f.diffuse + f.glossy) * splat(light.intensity) * (cos_theta / distance2), add);
    for (int lane = 0; lane < rays.count; ++lane) {
      if (shadow.active(lane) && !shadow.blocked(lane))
        radiance[rays.sample_lane[lane]] += add[lane];
    }
  }
}

}  // namespace dtracer
