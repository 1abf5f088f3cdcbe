#include "core/render/path_tracer.h"

#include <cmath>
#include <limits>

#include "core/render/area_lights_simd.h"
#include "core/render/material_lanes.h"
#include "core/render/phong_simd.h"
#include "core/render/ray_packet_simd.h"
#include "core/render/surface_simd.h"
#include "core/sampling/pixel_sampler_simd.h"
#include "core/sampling/simd.h"

namespace dtracer {

using namespace simd;

namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();

// The lanes whose scatterings + `more` are at most `limit` (B).
Mask lanes_within(Uints scatterings, uint32_t more, uint32_t limit) {
  const DU du;
  return hn::RebindMask(DF(), hn::Not(hn::Gt(scatterings + hn::Set(du, more), hn::Set(du, limit))));
}

// The Phong part's share of each event's energy: (1-r-t) kd, (1-r-t) ks, r, t.
EventWeightsLanes event_weights(const V3& kd, const V3& ks, Floats reflection, Floats refraction) {
  const Floats phong = max(zero(), splat(1.0f) - reflection - refraction);
  return {{phong * kd,
           phong * ks,
           {reflection, reflection, reflection},
           {refraction, refraction, refraction}}};
}

}  // namespace

// One camera sample per lane, advanced a scattering event at a time.
struct PathTracer::Paths {
  V3 origin, direction, throughput;
  // The density (event probability x direction pdf) with which the last
  // event chose `direction`, for weighing an emitter it hits against that
  // emitter's shadow ray. Infinite where no shadow ray competes (camera,
  // mirror and transmission rays; a ray through the surface): full weight.
  Floats scatter_pdf;
  // The hit the last event happened at (point and shading normal), where a
  // light picked among many was picked: its probability enters the MIS weight.
  V3 last_point, last_normal;
  V3 radiance;                        // the estimate so far
  Uints scatterings = hn::Zero(DU());  // events so far: the camera ray has had none
  Mask active;                         // the paths still going
  PixelSamplerLanes::State sampler;
};

// Where the active paths landed on scattering surfaces (SurfaceHit, a packet's lanes).
struct PathTracer::Hits {
  V3 point, side, normal;
  Floats offset, ior;
  Mask front_side, on_surface;
  PhongParamsLanes phong;  // kd and ks scaled by (1 - r - t), as in weights
  EventWeightsLanes weights;
  EventProbabilitiesLanes probabilities;
};

// The pair that picks each lane's next event and, rescaled, its direction.
struct PathTracer::EventPair {
  Floats u, v;
};

// One light point per lane (an area light's sample or a point light), picked
// with probability `selected`.
struct PathTracer::LightSamples {
  V3 point, normal, radiance;  // radiance: a point light's intensity
  Floats offset, area, selected;  // a point light has no offset and no area
  Mask is_area, taken;
};

PathTracer::PathTracer(const Scene& scene, const TraceScene& trace, uint32_t bounces,
                       Roulette roulette, TraceStats& stats)
    : scene_(scene),
      trace_(trace),
      lights_(trace.area_lights()),
      selection_(trace.light_selection()),
      bounces_(bounces),
      roulette_(roulette),
      stats_(stats) {}

void PathTracer::trace(const CameraPacket& camera, PacketRadiance& radiance) const {
  Paths paths;
  glm::vec3 directions[kLanes] = {};
  for (int lane = 0; lane < camera.count; ++lane) directions[lane] = camera.direction[lane];
  paths.sampler = PixelSamplerLanes::load(camera.sampler);
  paths.active = hn::FirstN(DF(), static_cast<size_t>(camera.count));
  paths.origin = splat(camera.origin);
  paths.direction = load3(directions);
  paths.throughput = splat(glm::vec3(1.0f));
  paths.scatter_pdf = splat(kInfinity);
  paths.last_point = paths.last_normal = paths.radiance = zero3();
  for (bool coherent = true;; coherent = false) {
    Hits hits;
    if (!intersect(paths, coherent, hits)) break;
    // Random numbers are drawn per path in a fixed order: the light
    // samples, then the event and its direction (drawn with the last light
    // sample, in one pass).
    EventPair event;
    add_direct_light(paths, hits, event);
    scatter(paths, hits, event);
  }
  glm::vec3 sums[kLanes];
  store3(paths.radiance, sums);
  for (int lane = 0; lane < camera.count; ++lane) radiance[lane] += sums[lane];
}

// Traces the active paths. Emitters count where the path may see them and
// end it (lights reflect nothing); misses end it (black beyond). Returns
// whether any path stands on a scattering surface.
bool PathTracer::intersect(Paths& paths, bool coherent, Hits& hits) const {
  if (!simd::any(paths.active)) return false;
  RayPacket packet;
  RayPacketLanes::set(packet, paths.active, paths.origin, paths.direction, splat(kInfinity));
  packet.intersect(trace_.handle(), coherent, stats_);
  paths.active = no_lanes();
  const Mask on = RayPacketLanes::hit(packet);
  if (!simd::any(on)) return false;
  const Ints f = hn::IfThenElseZero(
      hn::RebindMask(DI(), on),
      hn::LoadU(DI(), reinterpret_cast<const int32_t*>(RayPacketLanes::faces(packet))));
  const Floats u = select_zero(on, RayPacketLanes::u(packet));
  const Floats v = select_zero(on, RayPacketLanes::v(packet));
  const SurfaceHitsLanes h = make_surface_hits(trace_.faces(), f, u, v, paths.direction, on);
  // Emitters end their paths (lights reflect nothing); a lane on one seen
  // from the front adds its L_e.
  Mask surface = on;
  const AreaLights::Tables lights = lights_.tables();
  if (lights.light_of_face != nullptr) {
    const Ints light = h.light;
    const Mask emitter = hn::And(on, hn::RebindMask(DF(), hn::Gt(light, hn::Set(DI(), -1))));
    surface = hn::AndNot(emitter, on);
    const Mask lit = hn::And(emitter, h.front_side);
    if (simd::any(lit)) {
      // The MIS weight against the shadow ray the last hit sent to a point on
      // the same light; full weight where no shadow ray competed.
      const Ints index_of_light = hn::Max(light, hn::Zero(DI()));
      const V3 emitted = load_rows3(lights.face_radiance, hn::Mul(f, hn::Set(DI(), 3)));
      Floats weight = splat(1.0f);
      const Mask weighed = hn::AndNot(hn::IsInf(paths.scatter_pdf), lit);
      if (simd::any(weighed)) {
        const V3 to_light = h.point - paths.origin;
        const Floats cos_light = -dot(paths.direction, h.geometric_normal);
        // The chance the last hit's light selection had of picking this light.
        Floats selected = splat(1.0f);
        if (!selection_.samples_every_light()) {
          bool weighs[kLanes];
          store_mask(weighed, weighs);
          alignas(simd::kVectorBytes) int32_t index[kLanes];
          hn::Store(index_of_light, DI(), index);
          glm::vec3 point[kLanes], normal[kLanes];
          store3(paths.last_point, point);
          store3(paths.last_normal, normal);
          alignas(simd::kVectorBytes) float probability[kLanes] = {};
          for (int lane = 0; lane < kLanes; ++lane) {
            if (!weighs[lane]) continue;
            probability[lane] = selection_.probability(point[lane], normal[lane],
                                                       static_cast<uint32_t>(index[lane]));
          }
          selected = hn::Load(DF(), probability);
        }
        const Floats light_pdf =
            selected * solid_angle_pdf(dot(to_light, to_light),
                                       hn::GatherIndex(DF(), lights.area, index_of_light),
                                       cos_light);
        weight = select(weighed, power_heuristic(paths.scatter_pdf, light_pdf), weight);
      }
      paths.radiance = paths.radiance + select_zero(lit, paths.throughput * emitted * weight);
    }
  }
  if (!simd::any(surface)) return false;
  // The surface lanes' materials, gathered by material index from one table
  // (MaterialTable); the other lanes weigh nothing.
  const MaterialLanes m =
      gather_materials(scene_, trace_.materials(), trace_.faces(), f, h.material, u, v, surface);
  hits.point = h.point;
  hits.side = h.side;
  hits.normal = h.normal;
  hits.offset = h.offset;
  hits.ior = m.ior;
  hits.front_side = h.front_side;
  hits.on_surface = paths.active = surface;
  hits.weights = event_weights(m.kd, m.ks, m.reflection, m.refraction);
  hits.phong = {hits.weights.w[static_cast<size_t>(Event::kDiffuse)],
                hits.weights.w[static_cast<size_t>(Event::kGlossy)], m.exponent};
  // The event probabilities, Russian roulette included: the chance that the
  // path ends here sits in the kAbsorbed slot.
  if (roulette_ == Roulette::kThesis) {
    hits.probabilities = event_probabilities(hits.weights);
  } else {
    const Mask sure = lanes_within(paths.scatterings, 1, kRouletteStart);
    const Floats survival = select(
        sure, splat(1.0f), max_component(paths.throughput) * scattering_albedo(hits.weights));
    hits.probabilities = scattering_probabilities(hits.weights, survival);
  }
  return true;
}

// Next-event estimation, where a path stands on a diffuse or glossy surface
// and may still scatter (scatterings < B): a shadow ray to every light, or
// to one picked per hit when there are many (LightSelection). A light point
// is uniform on the light's area, MIS-weighted against the diffuse or glossy
// ray that may find the same light. Draws the next event's pair too, in the
// pass of the last light sample's (their hash chains overlap).
void PathTracer::add_direct_light(Paths& paths, const Hits& hits, EventPair& event) const {
  const Mask diffusely = hn::Not(hn::And(is_black(hits.weights.w[0]), is_black(hits.weights.w[1])));
  const Mask taken =
      hn::And(hn::And(hits.on_surface, diffusely), lanes_within(paths.scatterings, 1, bounces_));
  const AreaLights::Tables tables = lights_.tables();
  const uint32_t area_count = selection_.area_light_count();
  if (!selection_.samples_every_light()) {
    bool takes[kLanes];
    store_mask(taken, takes);
    glm::vec3 point[kLanes], normal[kLanes], position[kLanes] = {}, intensity[kLanes] = {};
    store3(hits.point, point);
    store3(hits.normal, normal);
    alignas(simd::kVectorBytes) int32_t light[kLanes] = {};
    Floats u, v;
    PixelSamplerLanes::two_uniform2(paths.sampler, taken, hits.on_surface, u, v, event.u, event.v);
    alignas(simd::kVectorBytes) float ux[kLanes], selected[kLanes] = {};
    hn::Store(u, DF(), ux);
    bool is_area[kLanes] = {};
    for (int lane = 0; lane < kLanes; ++lane) {
      if (!takes[lane]) continue;
      const LightSelection::Pick pick = selection_.pick(point[lane], normal[lane], ux[lane]);
      ux[lane] = pick.remapped_u;
      selected[lane] = pick.probability;
      if (pick.light < area_count) {
        light[lane] = static_cast<int32_t>(pick.light);
        is_area[lane] = true;
      } else {
        const PointLight& p = scene_.lights[pick.light - area_count];
        position[lane] = p.position;
        intensity[lane] = p.intensity;
      }
    }
    LightSamples samples{
        load3(position),    zero3(), load3(intensity), zero(), zero(), hn::Load(DF(), selected),
        load_mask(is_area), taken};
    if (simd::any(samples.is_area)) {
      const LightPointsLanes p =
          sample_area_lights(tables, hn::Load(DI(), light), hn::Load(DF(), ux), v);
      const Mask area = samples.is_area;
      samples.point = select(area, p.point, samples.point);
      samples.normal = select_zero(area, p.normal);
      samples.radiance = select(area, p.radiance, samples.radiance);
      samples.offset = select_zero(area, p.offset);
      samples.area = select_zero(area, p.area);
    }
    add_light_samples(paths, hits, samples);
    return;
  }
  if (area_count == 0)
    PixelSamplerLanes::uniform2(paths.sampler, hits.on_surface, event.u, event.v);
  for (uint32_t light = 0; light < area_count; ++light) {
    Floats u, v;
    if (light + 1 < area_count) {
      PixelSamplerLanes::uniform2(paths.sampler, taken, u, v);
    } else {
      PixelSamplerLanes::two_uniform2(paths.sampler, taken, hits.on_surface, u, v, event.u,
                                      event.v);
    }
    const LightPointsLanes p =
        sample_area_lights(tables, hn::Set(DI(), static_cast<int32_t>(light)), u, v);
    add_light_samples(
        paths, hits,
        {p.point, p.normal, p.radiance, p.offset, p.area, splat(1.0f), all_lanes(), taken});
  }
  for (const PointLight& light : scene_.lights) {
    add_light_samples(paths, hits,
                      {splat(light.position), zero3(), splat(light.intensity), zero(), zero(),
                       splat(1.0f), no_lanes(), taken});
  }
}

// Traces a shadow ray to each lane's light point and adds what it brings if
// unblocked. An area light's point is weighed against each Phong part's own
// sampling (power heuristic) where the path may still scatter towards it
// (scatterings + 2 <= B); a point light has no area, so no path can hit it
// and it stands alone.
void PathTracer::add_light_samples(Paths& paths, const Hits& hits, const LightSamples& s) const {
  const Mask taken = s.taken;
  if (!simd::any(taken)) return;
  const Mask is_area = s.is_area;
  const V3 origin = hits.point + hits.side * hits.offset;
  const V3 to_light = s.point - origin;
  const Floats distance2 = dot(to_light, to_light);
  const Floats distance = sqrt(distance2);
  const V3 wi = to_light / distance;
  const Floats cos_surface = dot(wi, hits.normal);
  const Floats cos_light = -dot(wi, s.normal);  // front side only
  Mask valid =
      hn::And(taken, hn::And(hn::Gt(cos_surface, zero()), hn::Gt(dot(wi, hits.side), zero())));
  valid = hn::And(valid, hn::Or(hn::Not(is_area), hn::Gt(cos_light, zero())));
  const Floats selected = s.selected;
  const Floats light_pdf = selected * solid_angle_pdf(distance2, s.area, cos_light);
  const PhongLobesLanes f = phong_lobes(hits.phong, hits.normal, wi, -paths.direction);
  const Floats diffuse_pdf =
      hits.probabilities.p[static_cast<size_t>(Event::kDiffuse)] * f.diffuse_pdf;
  const Floats glossy_pdf =
      hits.probabilities.p[static_cast<size_t>(Event::kGlossy)] * f.glossy_pdf;
  const Mask mis = hn::And(is_area, lanes_within(paths.scatterings, 2, bounces_));
  const V3 brdf = select(mis,
                         f.diffuse * power_heuristic(light_pdf, diffuse_pdf) +
                             f.glossy * power_heuristic(light_pdf, glossy_pdf),
                         f.diffuse + f.glossy);
  const Floats scale =
      select(is_area, cos_surface / light_pdf, cos_surface / (distance2 * selected));
  const V3 contribution = paths.throughput * brdf * s.radiance * scale;
  valid = hn::AndNot(is_black(contribution), valid);
  if (!simd::any(valid)) return;
  // A shadow ray spans origin to light point (t = 1) and stops short of it:
  // of an area light's own triangle by shadow_ray_end, of a point light by
  // kShadowRayEnd.
  RayPacket shadow;
  RayPacketLanes::set(
      shadow, valid, origin, to_light,
      select(is_area, shadow_ray_end(distance, s.offset, cos_light), splat(kShadowRayEnd)));
  shadow.occluded(trace_.handle(), false, stats_);
  paths.radiance = paths.radiance + select_zero(RayPacketLanes::unblocked(shadow), contribution);
}

// Picks the next event (Russian roulette: absorption ends the path) and
// turns the path. A diffuse or glossy ray is traced only if its hit can still
// scatter towards a light (scatterings + 2 <= B): at the last event the
// light samples stand alone (see add_light_samples). A specular ray is
// traced if its hit can show an emitter (scatterings + 1 <= B).
void PathTracer::scatter(Paths& paths, const Hits& hits, const EventPair& event) const {
  // One pair picks the event and, rescaled, the direction: the directions of
  // each event stay stratified.
  const Floats v = event.v;
  const EventChoiceLanes choice = choose_event(hits.probabilities, event.u);
  const Floats u = choice.remapped_u;
  const V3 wo = -paths.direction;
  const Mask lobes_traced = lanes_within(paths.scatterings, 2, bounces_);
  const Mask specular_traced = lanes_within(paths.scatterings, 1, bounces_);  // + 1 <= B
  const auto is = [&](Event e) {
    return hn::And(
        hits.on_surface,
        hn::RebindMask(DF(), hn::Eq(choice.event, hn::Set(DI(), static_cast<int32_t>(e)))));
  };
  V3 wi = zero3(), weight = zero3();
  Floats pdf = paths.scatter_pdf;
  const Mask diffuse = hn::And(is(Event::kDiffuse), lobes_traced);
  const Mask glossy = hn::And(is(Event::kGlossy), lobes_traced);
  const bool any_diffuse = simd::any(diffuse), any_glossy = simd::any(glossy);
  // A packet with both kinds draws both at once (the same bits, one sine,
  // cosine and basis).
  const V3 either = any_diffuse && any_glossy
                        ? sample_phong_diffuse_or_glossy(diffuse, hits.phong.exponent,
                                                         hits.normal, wo, u, v)
                        : zero3();
  if (any_diffuse) {
    const V3 d = any_glossy ? either : sample_phong_diffuse(hits.normal, u, v);
    wi = select(diffuse, d, wi);
    weight = select(diffuse, hits.weights.w[static_cast<size_t>(Event::kDiffuse)], weight);
    pdf = select(diffuse, choice.probability * phong_diffuse_pdf(hits.normal, d), pdf);
  }
  if (any_glossy) {
    const Floats n = hits.phong.exponent;
    const V3 g = any_diffuse ? either : sample_phong_glossy(n, hits.normal, wo, u, v);
    wi = select(glossy, g, wi);
    weight = select(glossy,
                    hits.weights.w[static_cast<size_t>(Event::kGlossy)] *
                        phong_glossy_weight(n, dot(g, hits.normal)),
                    weight);
    pdf = select(glossy, choice.probability * phong_glossy_pdf(n, hits.normal, g, wo), pdf);
  }
  const Mask mirror = hn::And(is(Event::kMirror), specular_traced);
  const Mask transmission = hn::And(is(Event::kTransmission), specular_traced);
  const Mask specular = hn::Or(mirror, transmission);
  if (simd::any(specular)) {
    // Snell's law about the normal on the incoming side; total internal
    // reflection reflects.
    const Floats eta = select(hits.front_side, splat(1.0f) / hits.ior, hits.ior);
    const RefractionLanes t = refraction(paths.direction, hits.normal, eta);
    const Mask refracts = hn::And(transmission, t.refracts);
    const V3 r = mirror_direction(hits.normal, wo);
    wi = select(specular, select(refracts, t.direction, r), wi);
    weight = select(mirror, hits.weights.w[static_cast<size_t>(Event::kMirror)], weight);
    weight =
        select(transmission, hits.weights.w[static_cast<size_t>(Event::kTransmission)], weight);
    pdf = select(specular, splat(kInfinity), pdf);
  }
  const Mask alive = hn::AndNot(is_black(weight), hits.on_surface);
  // Through the surface no shadow ray went: whatever emitter it meets counts fully.
  const Floats toward_side = dot(wi, hits.side);
  pdf = select(hn::Le(toward_side, zero()), splat(kInfinity), pdf);
  const V3 leave_side = select(hn::Ge(toward_side, zero()), hits.side, -hits.side);
  paths.throughput =
      select(alive, paths.throughput * (weight / choice.probability), paths.throughput);
  paths.scatter_pdf = select(alive, pdf, paths.scatter_pdf);
  paths.last_point = select(alive, hits.point, paths.last_point);
  paths.last_normal = select(alive, hits.normal, paths.last_normal);
  paths.origin = select(alive, hits.point + leave_side * hits.offset, paths.origin);
  paths.direction = select(alive, wi, paths.direction);
  paths.active = alive;
  paths.scatterings = hn::IfThenElse(hn::RebindMask(DU(), alive),
                                     paths.scatterings + hn::Set(DU(), 1u), paths.scatterings);
}

}  // namespace dtracer
