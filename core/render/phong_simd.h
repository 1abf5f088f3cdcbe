// The Phong BRDF, its sampling routines and the event choice of phong.h for
// eight lanes at once: the one implementation (phong.h's functions run it on
// one lane). Only for translation units built for the kernel's target.
#pragma once

#include "core/render/phong.h"
#include "core/sampling/simd.h"
#include "core/sampling/warps_simd.h"

namespace dtracer {

struct PhongParams8 {
  simd::V3 kd, ks;
  simd::F8 exponent;
};

struct PhongLobes8 {
  simd::V3 diffuse, glossy;
  simd::F8 diffuse_pdf, glossy_pdf;
};

inline simd::F8 phong_one_minus_cos_alpha(const simd::V3& normal, const simd::V3& wi,
                                          const simd::V3& wo) {
  using namespace simd;
  const V3 sum = wi + wo;
  const V3 tangential = sum - dot(normal, sum) * normal;
  const F8 along = dot(normal, wi) - dot(normal, wo);
  return splat(0.5f) * (dot(tangential, tangential) + along * along);
}

// Every lane's f_r parts; lanes where wi or wo is below the surface get zeros.
inline PhongLobes8 phong_lobes(const PhongParams8& p, const simd::V3& normal, const simd::V3& wi,
                               const simd::V3& wo) {
  using namespace simd;
  using warp_constants::kInv2Pi;
  using warp_constants::kInvPi;
  const F8 cos_i = dot(normal, wi);
  const M8 above = hn::And(hn::Gt(cos_i, zero()), hn::Gt(dot(normal, wo), zero()));
  PhongLobes8 out;
  out.diffuse = select_zero(above, p.kd * splat(kInvPi));
  out.diffuse_pdf = select_zero(above, cosine_hemisphere_pdf(cos_i));
  const M8 glossy = hn::AndNot(is_black(p.ks), above);
  // Purely diffuse packets (most of them) skip the lobe's log and exp.
  if (!any(glossy)) {
    out.glossy = zero3();
    out.glossy_pdf = zero();
    return out;
  }
  const F8 n = max(p.exponent, zero());
  const F8 cos_n = cos_power(phong_one_minus_cos_alpha(normal, wi, wo), n);
  out.glossy = select_zero(glossy, p.ks * ((n + splat(2.0f)) * splat(kInv2Pi) * cos_n));
  out.glossy_pdf = select_zero(glossy, (n + splat(1.0f)) * splat(kInv2Pi) * cos_n);
  return out;
}

inline simd::V3 mirror_direction(const simd::V3& normal, const simd::V3& wo) {
  using namespace simd;
  return normalize(splat(2.0f) * dot(normal, wo) * normal - wo);
}

inline simd::V3 sample_phong_diffuse(const simd::V3& normal, simd::F8 ux, simd::F8 uy) {
  return OrthonormalBasis8(normal).to_world(sample_cosine_hemisphere(ux, uy));
}

inline simd::F8 phong_diffuse_pdf(const simd::V3& normal, const simd::V3& wi) {
  return cosine_hemisphere_pdf(simd::dot(normal, wi));
}

inline simd::V3 sample_phong_glossy(simd::F8 exponent, const simd::V3& normal, const simd::V3& wo,
                                    simd::F8 ux, simd::F8 uy) {
  return OrthonormalBasis8(mirror_direction(normal, wo))
      .to_world(sample_phong_lobe(ux, uy, exponent));
}

// sample_phong_diffuse on the lanes of `diffuse` and sample_phong_glossy on
// the others, for a packet that draws both: one sine, one cosine and one
// basis serve both kinds, and each lane gets the bits of its own kind's
// function (the same operations on the same inputs).
inline simd::V3 sample_phong_diffuse_or_glossy(simd::M8 diffuse, simd::F8 exponent,
                                               const simd::V3& normal, const simd::V3& wo,
                                               simd::F8 ux, simd::F8 uy) {
  using namespace simd;
  const DiskPolar8 disk = concentric_disk_polar(ux, uy);
  const LobePolar8 lobe = phong_lobe_polar(ux, uy, exponent);
  const F8 phi = select(diffuse, disk.phi, lobe.phi);
  const F8 cos_phi = hn::Cos(DF(), phi), sin_phi = hn::Sin(DF(), phi);
  F8 x, y;
  concentric_disk_point(disk, cos_phi, sin_phi, x, y);
  const V3 local =
      select(diffuse, cosine_hemisphere_above(x, y), phong_lobe_direction(lobe, cos_phi, sin_phi));
  return OrthonormalBasis8(select(diffuse, normal, mirror_direction(normal, wo))).to_world(local);
}

inline simd::F8 phong_glossy_pdf(simd::F8 exponent, const simd::V3& normal, const simd::V3& wi,
                                 const simd::V3& wo) {
  return phong_lobe_pdf_1mcos(phong_one_minus_cos_alpha(normal, wi, wo), exponent);
}

inline simd::F8 phong_glossy_weight(simd::F8 exponent, simd::F8 cos_theta_i) {
  using namespace simd;
  const F8 n = max(exponent, zero());
  return select_zero(hn::Gt(cos_theta_i, zero()),
                     (n + splat(2.0f)) / (n + splat(1.0f)) * cos_theta_i);
}

// EventWeights and EventProbabilities of eight lanes, indexed by Event.
struct EventWeights8 {
  simd::V3 w[kScatterEvents];
};
struct EventProbabilities8 {
  simd::F8 p[kScatterEvents + 1];
};

inline EventProbabilities8 event_probabilities(const EventWeights8& weights) {
  using namespace simd;
  EventProbabilities8 out;
  F8 total = zero();
  for (size_t e = 0; e < kScatterEvents; ++e)
    total = total + (out.p[e] = max_channel(weights.w[e]));
  const M8 normalize = hn::Gt(total, splat(1.0f));
  for (size_t e = 0; e < kScatterEvents; ++e)
    out.p[e] = select(normalize, out.p[e] / total, out.p[e]);
  out.p[kScatterEvents] = select_zero(hn::Not(normalize), splat(1.0f) - total);
  return out;
}

inline simd::F8 scattering_albedo(const EventWeights8& weights) {
  using namespace simd;
  F8 total = zero();
  for (size_t e = 0; e < kScatterEvents; ++e) total = total + max_channel(weights.w[e]);
  return total;
}

inline EventProbabilities8 scattering_probabilities(const EventWeights8& weights,
                                                    simd::F8 survival) {
  using namespace simd;
  EventProbabilities8 out;
  const F8 total = scattering_albedo(weights);
  const M8 goes_on = hn::And(hn::Gt(total, zero()), hn::Gt(survival, zero()));
  survival = min(survival, splat(1.0f));
  for (size_t e = 0; e < kScatterEvents; ++e) {
    out.p[e] = select_zero(goes_on, max_channel(weights.w[e]) / total * survival);
  }
  out.p[kScatterEvents] = select(goes_on, splat(1.0f) - survival, splat(1.0f));
  return out;
}

struct EventChoice8 {
  simd::I8 event;  // an Event per lane
  simd::F8 probability;
  simd::F8 remapped_u;
};

// choose_event (phong.h) in every lane.
inline EventChoice8 choose_event(const EventProbabilities8& p, simd::F8 u) {
  using namespace simd;
  const auto remap = [](F8 u, F8 start, F8 width) {
    return min(max((u - start) / width, zero()), splat(0x1.fffffep-1f));
  };
  const DI di;
  EventChoice8 out{hn::Zero(di), zero(), zero()};
  F8 cumulative = zero(), last_p = zero();
  I8 last = hn::Set(di, static_cast<int32_t>(kScatterEvents));
  M8 decided = no_lanes();
  for (size_t e = 0; e < kScatterEvents; ++e) {
    const M8 possible = hn::Gt(p.p[e], zero());
    cumulative = select(possible, cumulative + p.p[e], cumulative);
    const M8 chosen = hn::AndNot(decided, hn::And(possible, hn::Lt(u, cumulative)));
    const I8 event = hn::Set(di, static_cast<int32_t>(e));
    out.event = hn::IfThenElse(hn::RebindMask(di, chosen), event, out.event);
    out.probability = select(chosen, p.p[e], out.probability);
    out.remapped_u = select(chosen, remap(u, cumulative - p.p[e], p.p[e]), out.remapped_u);
    decided = hn::Or(decided, chosen);
    last = hn::IfThenElse(hn::RebindMask(di, possible), event, last);
    last_p = select(possible, p.p[e], last_p);
  }
  // Past the rounded sum: absorption, or without it the last possible event.
  const M8 absorbs =
      hn::Or(hn::Gt(p.p[kScatterEvents], zero()),
             hn::RebindMask(DF(), hn::Eq(last, hn::Set(di, int32_t{kScatterEvents}))));
  const F8 absorbed = max(p.p[kScatterEvents], splat(1.0f) - cumulative);
  const M8 to_absorb = hn::AndNot(decided, absorbs);
  const M8 to_last = hn::AndNot(decided, hn::Not(absorbs));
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
