// A packet's rays (kPacketWidth: eight or sixteen) in Embree's SoA layout
// with their valid mask: the unit every integrator traces in (closest hit)
// or tests for occlusion (shadow rays).
#pragma once

#include <embree3/rtcore.h>

#include <algorithm>
#include <glm/vec3.hpp>
#include <limits>
#include <type_traits>
#include <vector>

#include "core/render/camera_packets.h"

namespace dtracer {

// Embree's packet types and calls of the kernel's width. Sixteen lanes trace
// their bounces and shadow rays as one packet too: split into two packets of
// eight (a one-off build, Zen 5) they were no faster (cornell 3.1-3.3 s
// against 2.6-3.0 s, glossy 1.09-1.26 s against 1.00-1.13 s).
namespace embree_packet {
static_assert(kPacketWidth == 8 || kPacketWidth == 16);
using RayHit = std::conditional_t<kPacketWidth == 8, RTCRayHit8, RTCRayHit16>;
using Ray = std::conditional_t<kPacketWidth == 8, RTCRay8, RTCRay16>;
inline void intersect(const int* valid, RTCScene scene, RTCIntersectContext* context,
                      RTCRayHit8* ray_hit) {
  rtcIntersect8(valid, scene, context, ray_hit);
}
inline void intersect(const int* valid, RTCScene scene, RTCIntersectContext* context,
                      RTCRayHit16* ray_hit) {
  rtcIntersect16(valid, scene, context, ray_hit);
}
inline void occluded(const int* valid, RTCScene scene, RTCIntersectContext* context, RTCRay8* ray) {
  rtcOccluded8(valid, scene, context, ray);
}
inline void occluded(const int* valid, RTCScene scene, RTCIntersectContext* context,
                     RTCRay16* ray) {
  rtcOccluded16(valid, scene, context, ray);
}
}  // namespace embree_packet

// A traced packet exactly as Embree saw it, kept by the benchmark to trace
// the same rays again with nothing else done (the throughput ceiling).
struct RecordedPacket {
  embree_packet::RayHit ray_hit;
  int valid[kPacketWidth];
  bool coherent;
  bool shadow;
};

// What a render traced: counts always, the rays themselves only on request.
struct TraceStats {
  uint64_t rays = 0;         // closest-hit rays
  uint64_t shadow_rays = 0;  // occlusion rays
  uint64_t packets = 0;      // rtcIntersect and rtcOccluded calls (8 or 16 wide)
  std::vector<RecordedPacket>* record = nullptr;
};

class RayPacket {
 public:
  RayPacket() {
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      valid_[lane] = 0;
      ray_hit_.ray.tnear[lane] = 0.0f;
      ray_hit_.ray.time[lane] = 0.0f;
      ray_hit_.ray.mask[lane] = 0xffffffffu;
      ray_hit_.ray.id[lane] = static_cast<unsigned>(lane);
      ray_hit_.ray.flags[lane] = 0;
      ray_hit_.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
    }
  }

  // `direction` need not be unit: t is measured in its lengths.
  void set(int lane, const glm::vec3& origin, const glm::vec3& direction,
           float tfar = std::numeric_limits<float>::infinity()) {
    embree_packet::Ray& r = ray_hit_.ray;
    r.org_x[lane] = origin.x;
    r.org_y[lane] = origin.y;
    r.org_z[lane] = origin.z;
    r.dir_x[lane] = direction.x;
    r.dir_y[lane] = direction.y;
    r.dir_z[lane] = direction.z;
    r.tfar[lane] = tfar;
    valid_[lane] = -1;
  }

  bool active(int lane) const { return valid_[lane] != 0; }
  bool any() const {
    for (int lane = 0; lane < kPacketWidth; ++lane) {
      if (valid_[lane] != 0) return true;
    }
    return false;
  }

  // Closest hit of every active lane.
  void intersect(RTCScene scene, bool coherent, TraceStats& stats) {
    stats.rays += active_count();
    ++stats.packets;
    if (stats.record) stats.record->push_back(recorded(coherent, false));
    RTCIntersectContext context = make_context(coherent);
    embree_packet::intersect(valid_, scene, &context, &ray_hit_);
  }
  bool hit(int lane) const { return ray_hit_.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID; }
  uint32_t face(int lane) const { return ray_hit_.hit.primID[lane]; }
  float u(int lane) const { return ray_hit_.hit.u[lane]; }
  float v(int lane) const { return ray_hit_.hit.v[lane]; }

  // Whether anything lies on each active lane's segment [0, tfar).
  void occluded(RTCScene scene, bool coherent, TraceStats& stats) {
    stats.shadow_rays += active_count();
    ++stats.packets;
    if (stats.record) stats.record->push_back(recorded(coherent, true));
    RTCIntersectContext context = make_context(coherent);
    embree_packet::occluded(valid_, scene, &context, &ray_hit_.ray);
  }

  // Traces a recorded packet again, as it was traced the first time.
  static void replay(RTCScene scene, RecordedPacket& packet) {
    RTCIntersectContext context = make_context(packet.coherent);
    if (packet.shadow) {
      embree_packet::occluded(packet.valid, scene, &context, &packet.ray_hit.ray);
    } else {
      embree_packet::intersect(packet.valid, scene, &context, &packet.ray_hit);
    }
  }
  // Embree marks an occluded ray by setting its tfar to -inf.
  bool blocked(int lane) const { return ray_hit_.ray.tfar[lane] < 0.0f; }

 private:
  friend struct RayPacketLanes;  // fills and reads all lanes as vectors (ray_packet_simd.h)

  uint64_t active_count() const {
    uint64_t n = 0;
    for (int lane = 0; lane < kPacketWidth; ++lane) n += valid_[lane] != 0;
    return n;
  }
  RecordedPacket recorded(bool coherent, bool shadow) const {
    RecordedPacket r;
    r.ray_hit = ray_hit_;
    std::copy_n(valid_, kPacketWidth, r.valid);
    r.coherent = coherent;
    r.shadow = shadow;
    return r;
  }
  static RTCIntersectContext make_context(bool coherent) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags =
        coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    return context;
  }

  alignas(4 * kPacketWidth) embree_packet::RayHit ray_hit_;
  alignas(4 * kPacketWidth) int valid_[kPacketWidth];
};

}  // namespace dtracer
