#include "core/render/path_tracer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/render/ray_packet.h"
#include "core/render/texture.h"
#include "core/sampling/warps.h"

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
                       Roulette roulette, TraceStats& stats)
    : scene_(scene),
      trace_(trace),
      lights_(trace.area_lights()),
      selection_(trace.light_selection()),
      bounces_(bounces),
      roulette_(roulette),
      stats_(stats) {}

// The event probabilities at a hit, Russian roulette included: the chance
// that the path ends here sits in the kAbsorbed slot.
EventProbabilities PathTracer::probabilities(const Path& path, const EventWeights& weights) const {
  if (roulette_ == Roulette::kThesis) return event_probabilities(weights);
  if (path.scatterings < kRouletteStart) return scattering_probabilities(weights, 1.0f);
  const glm::vec3& t = path.throughput;
  const float survival = std::max({t.x, t.y, t.z}) * scattering_albedo(weights);
  return scattering_probabilities(weights, survival);
}

void PathTracer::trace(const CameraPacket& camera, PacketRadiance& radiance) const {
  Path paths[kPacketWidth];
  for (int lane = 0; lane < camera.count; ++lane) {
    Path& p = paths[lane];
    p.origin = camera.origin;
    p.direction = camera.direction[lane];
    p.sampler = camera.sampler[lane];
    p.active = true;
  }
  for (bool coherent = true;; coherent = false) {
    Hits hits;
    if (!intersect(paths, coherent, hits, radiance)) return;
    // Random numbers are drawn per path in a fixed order: the light
    // samples, then the event and its direction.
    add_direct_light(paths, hits, radiance);
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      if (hits.on_surface[lane]) {
        scatter(paths[lane], hits.hit[lane], hits.weights[lane], hits.probabilities[lane]);
      }
    }
  }
}

// Traces the active paths. Emitters count where the path may see them and
// end it (lights reflect nothing); misses end it (black beyond). Returns
// whether any path stands on a scattering surface.
bool PathTracer::intersect(Path* paths, bool coherent, Hits& hits, PacketRadiance& radiance) const {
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
    const SurfaceHit hit =
        make_surface_hit(scene_, packet.face(lane), packet.u(lane), packet.v(lane), path.direction);
    if (lights_.emits(hit.face)) {
      if (hit.front_side) {
        radiance[lane] += path.throughput * lights_.emitted(hit.face) * emission_weight(path, hit);
      }
      path.active = false;
      continue;
    }
    const Material& m = scene_.materials[scene_.face_materials[hit.face]];
    hits.hit[lane] = hit;
    hits.weights[lane] = phong_event_weights({diffuse_at(scene_, m, hit), m.specular, m.exponent},
                                             m.reflection, m.refraction);
    hits.probabilities[lane] = probabilities(path, hits.weights[lane]);
    hits.on_surface[lane] = true;
    any = true;
  }
  return any;
}

// The MIS weight of an emitter the path's last ray hit, against the shadow
// ray the last hit sent to a point on the same light.
float PathTracer::emission_weight(const Path& path, const SurfaceHit& light_hit) const {
  if (std::isinf(path.scatter_pdf)) return 1.0f;
  const glm::vec3 to_light = light_hit.point - path.origin;
  const float cos_light = -glm::dot(path.direction, light_hit.geometric_normal);
  const uint32_t light = lights_.light_of(light_hit.face);
  const float light_pdf = selection_.probability(path.last_point, path.last_normal, light) *
                          lights_.solid_angle_pdf(light, glm::dot(to_light, to_light), cos_light);
  return power_heuristic(path.scatter_pdf, light_pdf);
}

// f_r for a light sample towards wi, each Phong part weighed against its own
// sampling. Where the path cannot scatter again (scatterings + 2 > B) no
// lobe ray is traced and the light sample stands alone.
glm::vec3 PathTracer::light_sample_brdf(const Path& path, const Hits& hits, int lane,
                                        const glm::vec3& wi, float light_pdf) const {
  const SurfaceHit& hit = hits.hit[lane];
  const Material& m = scene_.materials[scene_.face_materials[hit.face]];
  const PhongLobes f =
      phong_lobes(phong_of(m, hits.weights[lane]), hit.normal, wi, -path.direction);
  if (path.scatterings + 2 > bounces_) return f.diffuse + f.glossy;
  const EventProbabilities& p = hits.probabilities[lane];
  const float diffuse_pdf = p[static_cast<size_t>(Event::kDiffuse)] * f.diffuse_pdf;
  const float glossy_pdf = p[static_cast<size_t>(Event::kGlossy)] * f.glossy_pdf;
  return f.diffuse * power_heuristic(light_pdf, diffuse_pdf) +
         f.glossy * power_heuristic(light_pdf, glossy_pdf);
}

// Next-event estimation, where a path stands on a diffuse or glossy surface
// and may still scatter (scatterings < B): a shadow ray to every light, or
// to one picked per hit when there are many (LightSelection). A light point
// is uniform on the light's area, MIS-weighted against the diffuse or glossy
// ray that may find the same light.
void PathTracer::add_direct_light(Path* paths, const Hits& hits, PacketRadiance& radiance) const {
  const uint32_t area_count = selection_.area_light_count();
  if (!selection_.samples_every_light()) {
    RayPacket8 shadow;
    glm::vec3 contribution[kPacketWidth];
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      if (!takes_direct_light(paths[lane], hits, lane)) continue;
      glm::vec2 u = paths[lane].sampler.uniform2();
      const SurfaceHit& hit = hits.hit[lane];
      const LightSelection::Pick pick = selection_.pick(hit.point, hit.normal, u.x);
      u.x = pick.remapped_u;
      if (pick.light < area_count) {
        sample_area_light(paths[lane], hits, lane, pick.light, u, pick.probability, shadow,
                          contribution);
      } else {
        sample_point_light(paths[lane], hits, lane, scene_.lights[pick.light - area_count],
                           pick.probability, shadow, contribution);
      }
    }
    add_unblocked(shadow, contribution, radiance);
    return;
  }
  for (uint32_t light = 0; light < area_count; ++light) {
    RayPacket8 shadow;
    glm::vec3 contribution[kPacketWidth];
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      if (!takes_direct_light(paths[lane], hits, lane)) continue;
      const glm::vec2 u = paths[lane].sampler.uniform2();
      sample_area_light(paths[lane], hits, lane, light, u, 1.0f, shadow, contribution);
    }
    add_unblocked(shadow, contribution, radiance);
  }
  for (const PointLight& light : scene_.lights) {
    RayPacket8 shadow;
    glm::vec3 contribution[kPacketWidth];
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      if (!takes_direct_light(paths[lane], hits, lane)) continue;
      sample_point_light(paths[lane], hits, lane, light, 1.0f, shadow, contribution);
    }
    add_unblocked(shadow, contribution, radiance);
  }
}

// Sets `lane` of `shadow` to a ray towards the point u picks on area light
// `light`, chosen with probability `selected`, and the radiance it brings if
// unblocked; leaves the lane unset where the point cannot contribute.
void PathTracer::sample_area_light(const Path& path, const Hits& hits, int lane, uint32_t light,
                                   glm::vec2 u, float selected, RayPacket8& shadow,
                                   glm::vec3* contribution) const {
  const LightPoint point = lights_.sample(light, u);
  const SurfaceHit& hit = hits.hit[lane];
  const glm::vec3 origin = offset_origin(hit, hit.side);
  const glm::vec3 to_light = point.point - origin;
  const float distance2 = glm::dot(to_light, to_light);
  const glm::vec3 wi = to_light / std::sqrt(distance2);
  const float cos_surface = glm::dot(wi, hit.normal);
  const float cos_light = -glm::dot(wi, point.normal);  // front side only
  if (cos_surface <= 0.0f || cos_light <= 0.0f || glm::dot(wi, hit.side) <= 0.0f) return;
  // Area sampling: pdf = 1/A, in solid angle d^2 / (A cos').
  const float light_pdf = selected * lights_.solid_angle_pdf(light, distance2, cos_light);
  contribution[lane] = path.throughput * light_sample_brdf(path, hits, lane, wi, light_pdf) *
                       point.radiance * (cos_surface / light_pdf);
  if (is_black(contribution[lane])) return;
  shadow.set(lane, origin, to_light, shadow_ray_end(to_light, point, cos_light));
}

// The same for a point light (no area, so no MIS: no path can hit it).
void PathTracer::sample_point_light(const Path& path, const Hits& hits, int lane,
                                    const PointLight& light, float selected, RayPacket8& shadow,
                                    glm::vec3* contribution) const {
  const SurfaceHit& hit = hits.hit[lane];
  const glm::vec3 origin = offset_origin(hit, hit.side);
  const glm::vec3 to_light = light.position - origin;
  const float distance2 = glm::dot(to_light, to_light);
  const glm::vec3 wi = to_light / std::sqrt(distance2);
  const float cos_surface = glm::dot(wi, hit.normal);
  if (cos_surface <= 0.0f || glm::dot(wi, hit.side) <= 0.0f) return;
  const Material& m = scene_.materials[scene_.face_materials[hit.face]];
  const glm::vec3 f = phong_eval(phong_of(m, hits.weights[lane]), hit.normal, wi, -path.direction);
  contribution[lane] =
      path.throughput * f * light.intensity * (cos_surface / (distance2 * selected));
  if (is_black(contribution[lane])) return;
  shadow.set(lane, origin, to_light, kShadowRayEnd);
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

// Picks the next event (Russian roulette: absorption ends the path) and
// turns the path. A diffuse or glossy ray is traced only if its hit can still
// scatter towards a light (scatterings + 2 <= B): at the last event the
// light samples stand alone (see light_sample_brdf). A specular ray is
// traced if its hit can show an emitter (scatterings + 1 <= B).
void PathTracer::scatter(Path& path, const SurfaceHit& hit, const EventWeights& weights,
                         const EventProbabilities& probabilities) const {
  // One pair picks the event and, rescaled, the direction: the directions of
  // each event stay stratified.
  glm::vec2 u = path.sampler.uniform2();
  const EventChoice choice = choose_event(probabilities, u.x);
  u.x = choice.remapped_u;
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
      path.scatter_pdf = choice.probability * phong_diffuse_pdf(hit.normal, wi);
      break;
    case Event::kGlossy:
      if (after + 1 > bounces_) break;
      wi = sample_phong_glossy(m.exponent, hit.normal, wo, u);
      weight = weights[static_cast<size_t>(Event::kGlossy)] *
               phong_glossy_weight(m.exponent, glm::dot(wi, hit.normal));
      path.scatter_pdf = choice.probability * phong_glossy_pdf(m.exponent, hit.normal, wi, wo);
      break;
    case Event::kMirror:
    case Event::kTransmission: {
      if (after > bounces_) break;
      weight = weights[static_cast<size_t>(choice.event)];
      const float eta = hit.front_side ? 1.0f / m.ior : m.ior;
      if (choice.event == Event::kMirror || !refract(path.direction, hit.normal, eta, wi)) {
        wi = mirror_direction(hit.normal, wo);  // total internal reflection reflects
      }
      path.scatter_pdf = std::numeric_limits<float>::infinity();
      break;
    }
  }
  if (is_black(weight)) {
    path.active = false;
    return;
  }
  // Through the surface no shadow ray went: whatever emitter it meets counts fully.
  if (glm::dot(wi, hit.side) <= 0.0f) path.scatter_pdf = std::numeric_limits<float>::infinity();
  path.throughput *= weight / choice.probability;
  path.last_point = hit.point;
  path.last_normal = hit.normal;
  path.origin = leave(hit, wi);
  path.direction = wi;
  path.scatterings = after;
}

}  // namespace dtracer
