// The Phong BRDF, its sampling routines and the event choice of phong.h for
// a packet's lanes at once: the one implementation (phong.h's functions run it on
// one lane). Only for translation units built for the kernel's target.
#pragma once

#include "core/render/phong.h"
#include "core/sampling/simd.h"
#include "core/sampling/warps_simd.h"

namespace dtracer {

struct PhongParamsLanes {
  simd::V3 kd, ks;
  simd::Floats exponent;
};

struct PhongLobesLanes {
  simd::V3 diffuse, glossy;
  simd::Floats diffuse_pdf, glossy_pdf;
};

inline simd::Floats phong_one_minus_cos_alpha(const simd::V3& normal, const simd::V3& wi,
                                              const simd::V3& wo) {
  using namespace simd;
  const V3 sum = wi + wo;
  const V3 tangential = sum - dot(normal, sum) * normal;
  const Floats along = dot(normal, wi) - dot(normal, wo);
  return splat(0.5f) * (dot(tangential, tangential) + along * along);
}

// Every lane's f_r parts; lanes where wi or wo is below the surface get zeros.
inline PhongLobesLanes phong_lobes(const PhongParamsLanes& p, const simd::V3& normal,
                                   const simd::V3& wi, const simd::V3& wo) {
  using namespace simd;
  using warp_constants::kInv2Pi;
  using warp_constants::kInvPi;
  const Floats cos_i = dot(normal, wi);
  const Mask above = hn::And(hn::Gt(cos_i, zero()), hn::Gt(dot(normal, wo), zero()));
  PhongLobesLanes out;
  out.diffuse = select_zero(above, p.kd * splat(kInvPi));
  out.diffuse_pdf = select_zero(above, cosine_hemisphere_pdf(cos_i));
  const Mask glossy = hn::AndNot(is_black(p.ks), above);
  // Purely diffuse packets (most of them) skip the lobe's log and exp.
  if (!any(glossy)) {
    out.glossy = zero3();
    out.glossy_pdf = zero();
    return out;
  }
  const Floats n = max(p.exponent, zero());
  const Floats cos_n = cos_power(phong_one_minus_cos_alpha(normal, wi, wo), n);
  out.glossy = select_zero(glossy, p.ks * ((n + splat(2.0f)) * splat(kInv2Pi) * cos_n));
  out.glossy_pdf = select_zero(glossy, (n + splat(1.0f)) * splat(kInv2Pi) * cos_n);
  return out;
}

inline simd::V3 mirror_direction(const simd::V3& normal, const simd::V3& wo) {
  using namespace simd;
  return normalize(splat(2.0f) * dot(normal, wo) * normal - wo);
}

inline simd::V3 sample_phong_diffuse(const simd::V3& normal, simd::Floats ux, simd::Floats uy) {
  return OrthonormalBasisLanes(normal).to_world(sample_cosine_hemisphere(ux, uy));
}

inline simd::Floats phong_diffuse_pdf(const simd::V3& normal, const simd::V3& wi) {
  return cosine_hemisphere_pdf(simd::dot(normal, wi));
}

inline simd::V3 sample_phong_glossy(simd::Floats exponent, const simd::V3& normal,
                                    const simd::V3& wo, simd::Floats ux, simd::Floats uy) {
  return OrthonormalBasisLanes(mirror_direction(normal, wo))
      .to_world(sample_phong_lobe(ux, uy, exponent));
}

// sample_phong_diffuse on the lanes of `diffuse` and sample_phong_glossy on
// the others, for a packet that draws both: one sine, one cosine and one
// basis serve both kinds, and each lane gets the bits of its own kind's
// function (the same operations on the same inputs).
inline simd::V3 sample_phong_diffuse_or_glossy(simd::Mask diffuse, simd::Floats exponent,
                                               const simd::V3& normal, const simd::V3& wo,
                                               simd::Floats ux, simd::Floats uy) {
  using namespace simd;
  const DiskPolarLanes disk = concentric_disk_polar(ux, uy);
  const LobePolarLanes lobe = phong_lobe_polar(ux, uy, exponent);
  const Floats phi = select(diffuse, disk.phi, lobe.phi);
  const Floats cos_phi = hn::Cos(DF(), phi), sin_phi = hn::Sin(DF(), phi);
  Floats x, y;
  concentric_disk_point(disk, cos_phi, sin_phi, x, y);
  const V3 local =
      select(diffuse, cosine_hemisphere_above(x, y), phong_lobe_direction(lobe, cos_phi, sin_phi));
  return OrthonormalBasisLanes(select(diffuse, normal, mirror_direction(normal, wo)))
      .to_world(local);
}

inline simd::Floats phong_glossy_pdf(simd::Floats exponent, const simd::V3& normal,
                                     const simd::V3& wi, const simd::V3& wo) {
  return phong_lobe_pdf_1mcos(phong_one_minus_cos_alpha(normal, wi, wo), exponent);
}

inline simd::Floats phong_glossy_weight(simd::Floats exponent, simd::Floats cos_theta_i) {
  using namespace simd;
  const Floats n = max(exponent, zero());
  return select_zero(hn::Gt(cos_theta_i, zero()),
                     (n + splat(2.0f)) / (n + splat(1.0f)) * cos_theta_i);
}

// EventWeights and EventProbabilities of a packet's lanes, indexed by Event.
struct EventWeightsLanes {
  simd::V3 w[kScatterEvents];
};
struct EventProbabilitiesLanes {
  simd::Floats p[kScatterEvents + 1];
};

inline EventProbabilitiesLanes event_probabilities(const EventWeightsLanes& weights) {
  using namespace simd;
  EventProbabilitiesLanes out;
  Floats total = zero();
  for (size_t e = 0; e < kScatterEvents; ++e)
    total = total + (out.p[e] = max_channel(weights.w[e]));
  const Mask normalize = hn::Gt(total, splat(1.0f));
  for (size_t e = 0; e < kScatterEvents; ++e)
    out.p[e] = select(normalize, out.p[e] / total, out.p[e]);
  out.p[kScatterEvents] = select_zero(hn::Not(normalize), splat(1.0f) - total);
  return out;
}

inline simd::Floats scattering_albedo(const EventWeightsLanes& weights) {
  using namespace simd;
  Floats total = zero();
  for (size_t e = 0; e < kScatterEvents; ++e) total = total + max_channel(weights.w[e]);
  return total;
}

inline EventProbabilitiesLanes scattering_probabilities(const EventWeightsLanes& weights,
                                                        simd::Floats survival) {
  using namespace simd;
  EventProbabilitiesLanes out;
  const Floats total = scattering_albedo(weights);
  const Mask goes_on = hn::And(hn::Gt(total, zero()), hn::Gt(survival, zero()));
  survival = min(survival, splat(1.0f));
  for (size_t e = 0; e < kScatterEvents; ++e) {
    out.p[e] = select_zero(goes_on, max_channel(weights.w[e]) / total * survival);
  }
  out.p[kScatterEvents] = select(goes_on, splat(1.0f) - survival, splat(1.0f));
  return out;
}

struct EventChoiceLanes {
  simd::Ints event;  // an Event per lane
  simd::Floats probability;
  simd::Floats remapped_u;
};

// choose_event (phong.h) in every lane.
inline EventChoiceLanes choose_event(const EventProbabilitiesLanes& p, simd::Floats u) {
  using namespace simd;
  const auto remap = [](Floats u, Floats start, Floats width) {
    return min(max((u - start) / width, zero()), splat(0x1.fffffep-1f));
  };
  const DI di;
  EventChoiceLanes out{hn::Zero(di), zero(), zero()};
  Floats cumulative = zero(), last_p = zero();
  Ints last = hn::Set(di, static_cast<int32_t>(kScatterEvents));
  Mask decided = no_lanes();
  for (size_t e = 0; e < kScatterEvents; ++e) {
    const Mask possible = hn::Gt(p.p[e], zero());
    cumulative = select(possible, cumulative + p.p[e], cumulative);
    const Mask chosen = hn::AndNot(decided, hn::And(possible, hn::Lt(u, cumulative)));
    const Ints event = hn::Set(di, static_cast<int32_t>(e));
    out.event = hn::IfThenElse(hn::RebindMask(di, chosen), event, out.event);
    out.probability = select(chosen, p.p[e], out.probability);
    out.remapped_u = select(chosen, remap(u, cumulative - p.p[e], p.p[e]), out.remapped_u);
    decided = hn::Or(decided, chosen);
    last = hn::IfThenElse(hn::RebindMask(di, possible), event, last);
    last_p = select(possible, p.p[e], last_p);
  }
  // Past the rounded sum: absorption, or without it the last possible event.
  const Mask absorbs =
      hn::Or(hn::Gt(p.p[kScatterEvents], zero()),
             hn::RebindMask(DF(), hn::Eq(last, hn::Set(di, int32_t{kScatterEvents}))));
  const Floats absorbed = max(p.p[kScatterEvents], splat(1.0f) - cumulative);
  const Mask to_absorb = hn::AndNot(decided, absorbs);
  const Mask to_last = hn::AndNot(decided, hn::Not(absorbs));
  out.event = hn::IfThenElse(hn::RebindMask(di, to_absorb),
                             hn::Set(di, static_cast<int32_t>(Event::kAbsorbed)), out.event);
  out.probability = select(to_absorb, absorbed, out.probability);
  out.remapped_u = select(to_absorb, remap(u, cumulative, absorbed), out.remapped_u);
  out.event = hn::IfThenElse(hn::RebindMask(di, to_last), last, out.event);
  out.probability = select(to_last, last_p, out.probability);
  out.remapped_u = select(to_last, remap(u, cumulative - last_p, last_p), out.remapped_u);
  return out;
}

}  // namespace dtracer
