#include "core/path_tracer.h"

#include <cmath>

#include "core/ray_packet.h"
#include "core/texture.h"

namespace dtracer {
namespace {

// A new ray towards `direction` starts off the side of the surface it leaves by.
glm::vec3 leave(const SurfaceHit& hit, const glm::vec3& direction) {
  return offset_origin(hit, glm::dot(direction, hit.side) >= 0.0f ? hit.side : -hit.side);
}

PhongParams phong_of(const Material& m, const EventWeights& weights) {
  // weights hold (1-r-t) kd and (1-r-t) ks: the Phong part's share of energy.
  return {weights[static_cast<size_t>(Event::kDiffuse)],
          weights[static_cast<size_t>(Event::kGlossy)], m.exponent};
}

bool scatters_diffusely(const EventWeights& w) {
  return !is_black(w[static_cast<size_t>(Event::kDiffuse)]) ||
         !is_black(w[static_cast<size_t>(Event::kGlossy)]);
}

}  // namespace

PathTracer::PathTracer(const Scene& scene, const TraceScene& trace, uint32_t bounces,
                       TraceStats& stats)
    : scene_(scene), trace_(trace), lights_(trace.area_lights()), bounces_(bounces), stats_(stats) {}

void PathTracer::trace(const CameraPacket& camera, PacketRadiance& radiance) const {
  Path paths[kPacketWidth];
  for (int lane = 0; lane < camera.count; ++lane) {
    Path& p = paths[lane];
    p.origin = camera.origin;
    p.direction = camera.direction[lane];
    p.rng = camera.rng[lane];
    p.active = true;
  }
  for (bool coherent = true;; coherent = false) {
    Hits hits;
    if (!intersect(paths, coherent, hits, radiance)) return;
    // Random numbers are drawn per path in a fixed order: every light's
    // sample, then the event and its direction.
    add_area_lights(paths, hits, radiance);
    add_point_lights(paths, hits, radiance);
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      if (hits.on_surface[lane]) scatter(paths[lane], hits.hit[lane], hits.weights[lane]);
    }
  }
}

// Traces the active paths. Emitters count where the path may see them and
// end it (lights reflect nothing); misses end it (black beyond). Returns
// whether any path stands on a scattering surface.
bool PathTracer::intersect(Path* paths, bool coherent, Hits& hits,
                           PacketRadiance& radiance) const {
  RayPacket8 packet;
  for (int lane = 0; lane < kPacketWidth; ++lane) {
    if (paths[lane].active) packet.set(lane, paths[lane].origin, paths[lane].direction);
  }
  if (!packet.any()) return false;
  packet.intersect(trace_.handle(), coherent, stats_);
  bool any = false;
  for (int lane = 0; lane < kPacketWidth; ++lane) {
    Path& path = paths[lane];
    if (!path.active) continue;
    if (!packet.hit(lane)) {
      path.active = false;
      continue;
    }
    const SurfaceHit hit = make_surface_hit(scene_, packet.face(lane), packet.u(lane),
                                            packet.v(lane), path.direction);
    if (lights_.emits(hit.face)) {
      if (path.count_emission && hit.front_side) {
        radiance[lane] += path.throughput * lights_.emitted(hit.face);
      }
      path.active = false;
      continue;
    }
    const Material& m = scene_.materials[scene_.face_materials[hit.face]];
    hits.hit[lane] = hit;
    hits.weights[lane] = phong_event_weights({diffuse_at(scene_, m, hit), m.specular, m.exponent},
                                             m.reflection, m.refraction);
    hits.on_surface[lane] = true;
    any = true;
  }
  return any;
}

// Next-event estimation: where this hit may still scatter (scatterings < B),
// one shadow ray per area light to a uniform point on it. Emitters reached
// by the next diffuse or glossy ray are then not counted again.
void PathTracer::add_area_lights(Path* paths, const Hits& hits,
                                 PacketRadiance& radiance) const {
  for (uint32_t light = 0; light < lights_.count(); ++light) {
    RayPacket8 shadow;
    glm::vec3 contribution[kPacketWidth];
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      Path& path = paths[lane];
      if (!takes_direct_light(path, hits, lane)) continue;
      const float u_face = path.rng.uniform();
      const LightPoint point = lights_.sample(light, u_face, path.rng.uniform2());
      const SurfaceHit& hit = hits.hit[lane];
      const glm::vec3 origin = offset_origin(hit, hit.side);
      const glm::vec3 to_light = point.point - origin;
      const float distance2 = glm::dot(to_light, to_light);
      const glm::vec3 wi = to_light / std::sqrt(distance2);
      const float cos_surface = glm::dot(wi, hit.normal);
      const float cos_light = -glm::dot(wi, point.normal);  // front side only
      if (cos_surface <= 0.0f || cos_light <= 0.0f || glm::dot(wi, hit.side) <= 0.0f) continue;
      const Material& m = scene_.materials[scene_.face_materials[hit.face]];
      const glm::vec3 f = phong_eval(phong_of(m, hits.weights[lane]), hit.normal, wi,
                                     -path.direction);
      // Area sampling: pdf = 1/A, so the estimate is f L_e cos cos' / d^2 * A.
      contribution[lane] = path.throughput * f * point.radiance *
                           (cos_surface * cos_light / distance2 * lights_.area(light));
      if (is_black(contribution[lane])) continue;
      shadow.set(lane, origin, to_light, shadow_ray_end(to_light, point, cos_light));
    }
    add_unblocked(shadow, contribution, radiance);
  }
}

// Next-event estimation happens where a path stands on a diffuse or glossy
// surface and may still scatter (scatterings < B).
bool PathTracer::takes_direct_light(const Path& path, const Hits& hits, int lane) const {
  return hits.on_surface[lane] && path.scatterings < bounces_ &&
         scatters_diffusely(hits.weights[lane]);
}

// Traces the shadow packet; each lane whose ray reaches the light adds its
// contribution.
void PathTracer::add_unblocked(RayPacket8& shadow, const glm::vec3* contribution,
                               PacketRadiance& radiance) const {
  if (!shadow.any()) return;
  shadow.occluded(trace_.handle(), false, stats_);
  for (int lane = 0; lane < kPacketWidth; ++lane) {
    if (shadow.active(lane) && !shadow.blocked(lane)) radiance[lane] += contribution[lane];
  }
}

void PathTracer::add_point_lights(Path* paths, const Hits& hits,
                                  PacketRadiance& radiance) const {
  for (const PointLight& light : scene_.lights) {
    RayPacket8 shadow;
    glm::vec3 contribution[kPacketWidth];
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      const Path& path = paths[lane];
      if (!takes_direct_light(path, hits, lane)) continue;
      const SurfaceHit& hit = hits.hit[lane];
      const glm::vec3 origin = offset_origin(hit, hit.side);
      const glm::vec3 to_light = light.position - origin;
      const float distance2 = glm::dot(to_light, to_light);
      const glm::vec3 wi = to_light / std::sqrt(distance2);
      const float cos_surface = glm::dot(wi, hit.normal);
      if (cos_surface <= 0.0f || glm::dot(wi, hit.side) <= 0.0f) continue;
      const Material& m = scene_.materials[scene_.face_materials[hit.face]];
      const glm::vec3 f = phong_eval(phong_of(m, hits.weights[lane]), hit.normal, wi,
                                     -path.direction);
      contribution[lane] = path.throughput * f * light.intensity * (cos_surface / distance2);
      if (is_black(contribution[lane])) continue;
      shadow.set(lane, origin, to_light, kShadowRayEnd);
    }
    add_unblocked(shadow, contribution, radiance);
  }
}

// Picks the next event (Russian roulette: absorption ends the path) and
// turns the path. A diffuse or glossy ray only helps if its hit can still
// scatter towards a light (scatterings + 2 <= B); a specular ray, if its hit
// can show an emitter (scatterings + 1 <= B).
void PathTracer::scatter(Path& path, const SurfaceHit& hit, const EventWeights& weights) const {
  const EventChoice choice = choose_event(weights, path.rng.uniform());
  const glm::vec2 u = path.rng.uniform2();
  const glm::vec3 wo = -path.direction;
  const Material& m = scene_.materials[scene_.face_materials[hit.face]];
  const uint32_t after = path.scatterings + 1;
  glm::vec3 wi{0.0f}, weight{0.0f};
  switch (choice.event) {
    case Event::kAbsorbed:
      path.active = false;
      return;
    case Event::kDiffuse:
      if (after + 1 > bounces_) break;
      wi = sample_phong_diffuse(hit.normal, u);
      weight = weights[static_cast<size_t>(Event::kDiffuse)];
      path.count_emission = false;
      break;
    case Event::kGlossy:
      if (after + 1 > bounces_) break;
      wi = sample_phong_glossy(m.exponent, hit.normal, wo, u);
      weight = weights[static_cast<size_t>(Event::kGlossy)] *
               phong_glossy_weight(m.exponent, glm::dot(wi, hit.normal));
      path.count_emission = false;
      break;
    case Event::kMirror:
    case Event::kTransmission: {
      if (after > bounces_) break;
      weight = weights[static_cast<size_t>(choice.event)];
      const float eta = hit.front_side ? 1.0f / m.ior : m.ior;
      if (choice.event == Event::kMirror || !refract(path.direction, hit.normal, eta, wi)) {
        wi = mirror_direction(hit.normal, wo);  // total internal reflection reflects
      }
      path.count_emission = true;
      break;
    }
  }
  if (is_black(weight)) {
    path.active = false;
    return;
  }
  path.throughput *= weight / choice.probability;
  path.origin = leave(hit, wi);
  path.direction = wi;
  path.scatterings = after;
}

}  // namespace dtracer
