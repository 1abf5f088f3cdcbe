#include "core/render/whitted.h"

#include <cassert>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/render/phong.h"
#include "core/render/ray_packet.h"
#include "core/render/surface.h"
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

void WhittedIntegrator::trace_packet(const WhittedRayPacket& rays,
                                     PacketRadiance& radiance) {
  RayPacket8 packet;
  for (int lane = 0; lane < rays.count; ++lane) {
    packet.set(lane, rays.origin[lane], rays.direction[lane]);
  }
  packet.intersect(trace_.handle(), rays.depth == 0, stats_);

  SurfaceHit hits[kPacketWidth];
  glm::vec3 phong_weight[kPacketWidth];
  PhongParams phong[kPacketWidth];
  bool lit[kPacketWidth] = {};
  WhittedRayPacket mirror, refracted;
  mirror.depth = refracted.depth = rays.depth + 1;
  for (int lane = 0; lane < rays.count; ++lane) {
    if (!packet.hit(lane)) continue;
    const glm::vec3& d = rays.direction[lane];
    const SurfaceHit& hit = hits[lane] =
        make_surface_hit(scene_, packet.face(lane), packet.u(lane), packet.v(lane), d);
    const Material& m = scene_.materials[scene_.face_materials[hit.face]];
    phong_weight[lane] = rays.weight[lane] * (1.0f - m.reflection - m.refraction);
    phong[lane] = {diffuse_at(scene_, m, hit), m.specular, m.exponent};
    lit[lane] = !is_black(phong_weight[lane]) && !(is_black(phong[lane].kd) && is_black(m.specular));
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

  // Direct term: one shadow packet per point light.
  for (const PointLight& light : scene_.lights) {
    RayPacket8 shadow;
    glm::vec3 to_light[kPacketWidth];
    for (int lane = 0; lane < rays.count; ++lane) {
      if (!lit[lane]) continue;
      const glm::vec3 origin = offset_origin(hits[lane], hits[lane].side);
      to_light[lane] = light.position - origin;
      if (glm::dot(to_light[lane], hits[lane].normal) <= 0.0f) continue;
      shadow.set(lane, origin, to_light[lane], kShadowRayEnd);
    }
    if (!shadow.any()) continue;
    shadow.occluded(trace_.handle(), rays.depth == 0, stats_);
    for (int lane = 0; lane < rays.count; ++lane) {
      if (!shadow.active(lane) || shadow.blocked(lane)) continue;
      const SurfaceHit& hit = hits[lane];
      const float distance2 = glm::dot(to_light[lane], to_light[lane]);
      const glm::vec3 wi = to_light[lane] / std::sqrt(distance2);
      const float cos_theta = glm::dot(wi, hit.normal);
      const glm::vec3 f = phong_eval(phong[lane], hit.normal, wi, -rays.direction[lane]);
      radiance[rays.sample_lane[lane]] +=
          phong_weight[lane] * f * light.intensity * (cos_theta / distance2);
    }
  }

  if (refracted.count > 0) push(refracted);
  if (mirror.count > 0) push(mirror);
}

}  // namespace dtracer
