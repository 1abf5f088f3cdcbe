#include "core/render/whitted.h"

#include <limits>
#include <stdexcept>

#include "core/render/material_lanes.h"
#include "core/render/phong_simd.h"
#include "core/render/ray_packet_simd.h"
#include "core/render/surface_simd.h"
#include "core/sampling/simd.h"

namespace dtracer {

using namespace simd;

// A child ray keeps its parent's lane, so a lane's radiance is one sum over
// its ray tree, in the tree's depth-first order.
struct WhittedIntegrator::Rays {
  V3 origin, direction;  // direction unit
  V3 weight;             // the share of the camera sample's radiance this ray carries
  Mask active;
  uint32_t depth = 0;
};

namespace {

// The direct term: one shadow packet per point light from `origin` (the hit
// offset to the side the ray came from) on the lanes `shaded`, each adding
// its Phong-lit share `weight` where the light is in view.
void add_point_lights(const Scene& scene, RTCScene handle, bool coherent, TraceStats& stats,
                      const V3& origin, const V3& n, const V3& wo, const PhongParamsLanes& params,
                      const V3& weight, Mask shaded, V3& radiance) {
  for (const PointLight& light : scene.lights) {
    const V3 to_light = splat(light.position) - origin;
    const Mask toward = hn::And(shaded, hn::Gt(dot(to_light, n), zero()));
    if (!simd::any(toward)) continue;
    RayPacket shadow;
    RayPacketLanes::set(shadow, toward, origin, to_light, splat(kShadowRayEnd));
    shadow.occluded(handle, coherent, stats);
    const Floats distance2 = dot(to_light, to_light);
    const V3 wi = to_light / sqrt(distance2);
    const Floats cos_theta = dot(wi, n);
    const PhongLobesLanes f = phong_lobes(params, n, wi, wo);
    const V3 add =
        weight * (f.diffuse + f.glossy) * splat(light.intensity) * (cos_theta / distance2);
    radiance = select(RayPacketLanes::unblocked(shadow), radiance + add, radiance);
  }
}

}  // namespace

struct WhittedIntegrator::Radiance {
  V3 sum;
};

WhittedIntegrator::WhittedIntegrator(const Scene& scene, const TraceScene& trace, uint32_t depth,
                                     TraceStats& stats)
    : scene_(scene), trace_(trace), depth_limit_(depth), stats_(stats), stack_(size_t{depth} + 2) {}

WhittedIntegrator::~WhittedIntegrator() = default;

void WhittedIntegrator::push(const Rays& rays) {
  if (stack_size_ == stack_.size()) throw std::logic_error("Whitted ray stack overflow");
  stack_[stack_size_++] = rays;
}

void WhittedIntegrator::trace(const CameraPacket& camera, PacketRadiance& radiance) {
  glm::vec3 directions[kLanes] = {};
  for (int lane = 0; lane < camera.count; ++lane) directions[lane] = camera.direction[lane];
  Rays primary;
  primary.origin = splat(camera.origin);
  primary.direction = load3(directions);
  primary.weight = splat(glm::vec3(1.0f));
  primary.active = hn::FirstN(DF(), static_cast<size_t>(camera.count));
  push(primary);
  Radiance sum{load3(radiance.data())};
  while (stack_size_ > 0) {
    trace_packet(stack_[--stack_size_], sum);
  }
  store3(sum.sum, radiance.data());
}

void WhittedIntegrator::trace_packet(const Rays& rays, Radiance& radiance) {
  RayPacket packet;
  RayPacketLanes::set(packet, rays.active, rays.origin, rays.direction,
                      splat(std::numeric_limits<float>::infinity()));
  packet.intersect(trace_.handle(), rays.depth == 0, stats_);
  const Mask landed = RayPacketLanes::hit(packet);
  if (!simd::any(landed)) return;

  const Ints face = hn::IfThenElseZero(
      hn::RebindMask(DI(), landed),
      hn::LoadU(DI(), reinterpret_cast<const int32_t*>(RayPacketLanes::faces(packet))));
  const Floats u = select_zero(landed, RayPacketLanes::u(packet));
  const Floats v = select_zero(landed, RayPacketLanes::v(packet));
  const SurfaceHitsLanes h = make_surface_hits(trace_.faces(), face, u, v, rays.direction, landed);
  const MaterialLanes m =
      gather_materials(scene_, trace_.materials(), trace_.faces(), face, h.material, u, v, landed);
  // Where the mirror ray and the shadow rays leave from.
  const V3 above = h.point + h.side * h.offset;

  // The mirror and refraction children: pushed last, so that `rays` (the
  // stack's top entry) is read in place until then; either way they add
  // their radiance after this packet's.
  Rays refracted, mirror;
  refracted.active = mirror.active = no_lanes();
  refracted.depth = mirror.depth = rays.depth + 1;
  if (rays.depth < depth_limit_) {
    V3 mirror_weight = rays.weight * m.reflection;
    if (trace_.materials().any_refractive()) {
      const Mask refractive = hn::And(landed, hn::Gt(m.refraction, zero()));
      if (simd::any(refractive)) {
        const Floats eta = select(h.front_side, splat(1.0f) / m.ior, m.ior);
        const RefractionLanes t = refraction(rays.direction, h.normal, eta);
        refracted.active = hn::And(refractive, t.refracts);
        refracted.origin = h.point + (-h.side) * h.offset;
        refracted.direction = t.direction;
        refracted.weight = rays.weight * m.refraction;
        // Total internal reflection: the refracted share is mirrored.
        mirror_weight = select(hn::AndNot(t.refracts, refractive),
                               mirror_weight + rays.weight * m.refraction, mirror_weight);
      }
    }
    mirror.active = hn::AndNot(is_black(mirror_weight), landed);
    mirror.origin = above;
    mirror.direction = mirror_direction(h.normal, -rays.direction);
    mirror.weight = mirror_weight;
  }

  const V3 weight = rays.weight * (splat(1.0f) - m.reflection - m.refraction);
  const Mask shaded =
      hn::AndNot(hn::Or(is_black(weight), hn::And(is_black(m.kd), is_black(m.ks))), landed);
  if (!scene_.lights.empty() && simd::any(shaded)) {
    add_point_lights(scene_, trace_.handle(), rays.depth == 0, stats_, above, h.normal,
                     -rays.direction, {m.kd, m.ks, m.exponent}, weight, shaded, radiance.sum);
  }
  if (simd::any(refracted.active)) push(refracted);
  if (simd::any(mirror.active)) push(mirror);
}

}  // namespace dtracer
