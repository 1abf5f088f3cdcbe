// RayPacket filled from and read into the kernel's vectors: Embree's
// packet is structure of arrays like them, so each coordinate is one store
// and each result one load, with no per-lane copies between. Only for
// translation units built for the kernel's target (core/render).
#pragma once

#include "core/render/ray_packet.h"
#include "core/sampling/simd.h"

namespace dtracer {

struct RayPacketLanes {
  // The rays origin + t direction, t in [0, tfar), on the lanes of `lanes`;
  // the other lanes are not traced.
  static void set(RayPacket& packet, simd::Mask lanes, const simd::V3& origin,
                  const simd::V3& direction, simd::Floats tfar) {
    using namespace simd;
    embree_packet::Ray& r = packet.ray_hit_.ray;
    hn::Store(origin.x, DF(), r.org_x);
    hn::Store(origin.y, DF(), r.org_y);
    hn::Store(origin.z, DF(), r.org_z);
    hn::Store(direction.x, DF(), r.dir_x);
    hn::Store(direction.y, DF(), r.dir_y);
    hn::Store(direction.z, DF(), r.dir_z);
    hn::Store(tfar, DF(), r.tfar);
    hn::Store(hn::VecFromMask(DI(), hn::RebindMask(DI(), lanes)), DI(), packet.valid_);
  }
  // The lanes that were traced (set valid).
  static simd::Mask traced(const RayPacket& packet) {
    using namespace simd;
    return hn::RebindMask(DF(), hn::Ne(hn::Load(DI(), packet.valid_), hn::Zero(DI())));
  }
  // After intersect: the lanes that were traced and hit something.
  static simd::Mask hit(const RayPacket& packet) {
    using namespace simd;
    const Ints geometry =
        hn::Load(DI(), reinterpret_cast<const int32_t*>(packet.ray_hit_.hit.geomID));
    const Mask hits = hn::RebindMask(
        DF(), hn::Ne(geometry, hn::Set(DI(), static_cast<int32_t>(RTC_INVALID_GEOMETRY_ID))));
    return hn::And(traced(packet), hits);
  }
  // After occluded: the lanes that were traced and found nothing in the way
  // (Embree sets an occluded ray's tfar to -inf).
  static simd::Mask unblocked(const RayPacket& packet) {
    using namespace simd;
    return hn::AndNot(hn::Lt(hn::Load(DF(), packet.ray_hit_.ray.tfar), simd::zero()),
                      traced(packet));
  }
  static const uint32_t* faces(const RayPacket& packet) { return packet.ray_hit_.hit.primID; }
  static simd::Floats u(const RayPacket& packet) {
    return simd::hn::Load(simd::DF(), packet.ray_hit_.hit.u);
  }
  static simd::Floats v(const RayPacket& packet) {
    return simd::hn::Load(simd::DF(), packet.ray_hit_.hit.v);
  }
};

}  // namespace dtracer
