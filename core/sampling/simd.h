// The kernel's vectors: one float lane per path of a packet, through Google
// Highway with static dispatch, in one of two builds of the same source
// (CMakeLists.txt, DTRACER_KERNEL_LANES): eight lanes of AVX2 + FMA
// (x86-64-v3: dtracer_client) or sixteen of AVX-512 (x86-64-v4:
// dtracer_client_avx512, which dtracer_client hands over to on a CPU that has
// it). The lanes never meet (no sums across them) and Highway's vector math
// uses only correctly rounded operations, the same ones in both builds (no
// approximate reciprocals, which differ between Intel and AMD; no FMA
// contraction), so a path's numbers are the same bits in either width on
// every node (Embree's traversal, which picks its kernels by CPU, is the
// exception: docs/performance.md, "The kernel's vectors").
//
// SoA: a V3 holds kLanes 3-vectors, x, y and z each a vector of kLanes floats.
#pragma once

#include <hwy/highway.h>

#include <cstdint>
#include <glm/vec3.hpp>

#ifndef DTRACER_KERNEL_LANES
#error "the kernel's width comes from the build (DTRACER_KERNEL_LANES, see CMakeLists.txt)"
#endif
static_assert((DTRACER_KERNEL_LANES == 8 && HWY_STATIC_TARGET == HWY_AVX2) ||
                  (DTRACER_KERNEL_LANES == 16 && HWY_STATIC_TARGET == HWY_AVX3),
              "eight lanes are built for x86-64-v3 (AVX2), sixteen for x86-64-v4 (AVX-512)");

namespace dtracer::simd {

namespace hn = hwy::HWY_NAMESPACE;

inline constexpr int kLanes = DTRACER_KERNEL_LANES;
// The alignment of a vector's worth of 32-bit lanes in memory (hn::Load).
inline constexpr int kVectorBytes = 4 * kLanes;
using DF = hn::FixedTag<float, kLanes>;
using DI = hn::FixedTag<int32_t, kLanes>;
using DU = hn::FixedTag<uint32_t, kLanes>;
using Floats = hn::Vec<DF>;
using Ints = hn::Vec<DI>;
using Uints = hn::Vec<DU>;
using Mask = hn::Mask<DF>;

inline Floats splat(float v) {
  return hn::Set(DF(), v);
}
inline Floats zero() {
  return hn::Zero(DF());
}
inline Floats load(const float* p) {
  return hn::LoadU(DF(), p);
}
inline void store(Floats v, float* p) {
  hn::StoreU(v, DF(), p);
}
inline float lane(Floats v, int i) {
  return hn::ExtractLane(v, static_cast<size_t>(i));
}
inline Mask no_lanes() {
  return hn::FirstN(DF(), 0);
}
inline Mask all_lanes() {
  return hn::FirstN(DF(), kLanes);
}
inline Floats select(Mask m, Floats yes, Floats no) {
  return hn::IfThenElse(m, yes, no);
}
inline Floats select_zero(Mask m, Floats yes) {
  return hn::IfThenElseZero(m, yes);
}
inline bool any(Mask m) {
  return !hn::AllFalse(DF(), m);
}
// Lane i of a mask as a bool array.
inline void store_mask(Mask m, bool* out) {
  alignas(kVectorBytes) int32_t bits[kLanes];
  hn::Store(hn::VecFromMask(DI(), hn::RebindMask(DI(), m)), DI(), bits);
  for (int i = 0; i < kLanes; ++i) out[i] = bits[i] != 0;
}
inline Mask load_mask(const bool* in) {
  alignas(kVectorBytes) int32_t bits[kLanes];
  for (int i = 0; i < kLanes; ++i) bits[i] = in[i] ? -1 : 0;
  return hn::RebindMask(DF(), hn::MaskFromVec(hn::Load(DI(), bits)));
}

// IEEE operations only (Highway's + - * / and these): each is correctly
// rounded, so the order written is the order computed (the build has
// -ffp-contract=off; no fused forms here).
inline Floats operator-(Floats a) {
  return hn::Neg(a);
}
inline Floats min(Floats a, Floats b) {
  return hn::Min(a, b);
}
inline Floats max(Floats a, Floats b) {
  return hn::Max(a, b);
}
inline Floats abs(Floats a) {
  return hn::Abs(a);
}
inline Floats sqrt(Floats a) {
  return hn::Sqrt(a);
}
inline Floats floor(Floats a) {
  return hn::Floor(a);
}

struct V3 {
  Floats x, y, z;
};

inline V3 splat(const glm::vec3& v) {
  return {splat(v.x), splat(v.y), splat(v.z)};
}
inline V3 zero3() {
  return {zero(), zero(), zero()};
}
inline V3 operator+(const V3& a, const V3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline V3 operator-(const V3& a, const V3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline V3 operator-(const V3& a) {
  return {-a.x, -a.y, -a.z};
}
inline V3 operator*(const V3& a, const V3& b) {
  return {a.x * b.x, a.y * b.y, a.z * b.z};
}
inline V3 operator*(const V3& a, Floats s) {
  return {a.x * s, a.y * s, a.z * s};
}
inline V3 operator*(Floats s, const V3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline V3 operator/(const V3& a, Floats s) {
  return {a.x / s, a.y / s, a.z / s};
}
// glm's order: x*x + y*y + z*z, left to right.
inline Floats dot(const V3& a, const V3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
inline V3 normalize(const V3& a) {
  return a * (splat(1.0f) / sqrt(dot(a, a)));
}
inline V3 select(Mask m, const V3& yes, const V3& no) {
  return {select(m, yes.x, no.x), select(m, yes.y, no.y), select(m, yes.z, no.z)};
}
inline V3 select_zero(Mask m, const V3& yes) {
  return {select_zero(m, yes.x), select_zero(m, yes.y), select_zero(m, yes.z)};
}
inline Floats max_component(const V3& a) {
  return max(max(a.x, a.y), a.z);
}
// max(x, y, z, 0): the brightest channel of a colour.
inline Floats max_channel(const V3& a) {
  return max(max_component(a), zero());
}
inline Mask is_black(const V3& c) {
  const Floats z = zero();
  return hn::And(hn::And(hn::Le(c.x, z), hn::Le(c.y, z)), hn::Le(c.z, z));
}
inline glm::vec3 lane(const V3& v, int i) {
  return {lane(v.x, i), lane(v.y, i), lane(v.z, i)};
}

// Rows of a table read as columns: lane i's row starts at base + offset[i]
// (in floats) and column k of the result holds float k of each lane's row.
// One load per row half and a transpose in registers cost a fraction of a
// gather per column (Zen 3 splits a gather into a load per lane plus its
// bookkeeping), and the values are the same bits. Eight lanes at a time (the
// AVX2 transposes); sixteen lanes join two such halves.
namespace rows_detail {

using DH = hn::FixedTag<float, 8>;
using FH = hn::Vec<DH>;

// Four rows per 128-bit half (lanes 0-3 below, 4-7 above) into four columns.
inline void transpose_halves(const __m256 (&r)[4], FH* columns, int count) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]);  // r0[0] r1[0] r0[1] r1[1]
  const __m256 t1 = _mm256_unpackhi_ps(r[0], r[1]);  // r0[2] r1[2] r0[3] r1[3]
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]);
  const __m256 t3 = _mm256_unpackhi_ps(r[2], r[3]);
  columns[0] = FH{_mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0))};
  columns[1] = FH{_mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2))};
  columns[2] = FH{_mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0))};
  if (count > 3) columns[3] = FH{_mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2))};
}

template <int kHalves>
inline void load_columns8(const float* base, const int32_t* at, int32_t first, FH* columns) {
  for (int h = 0; h < kHalves; ++h) {
    __m256 r[4];
    for (int k = 0; k < 4; ++k) {
      const float* low = base + at[k] + first + 4 * h;
      const float* high = base + at[k + 4] + first + 4 * h;
      r[k] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(low)), _mm_loadu_ps(high), 1);
    }
    transpose_halves(r, columns + 4 * h, 4);
  }
}

// Masked loads, which read nothing past the third float.
inline void load_rows3_8(const float* base, const int32_t* at, FH* columns) {
  const __m128i first3 = _mm_setr_epi32(-1, -1, -1, 0);
  __m256 r[4];
  for (int k = 0; k < 4; ++k) {
    r[k] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_maskload_ps(base + at[k], first3)),
                                _mm_maskload_ps(base + at[k + 4], first3), 1);
  }
  transpose_halves(r, columns, 3);
}

// A 64-bit load per lane and a transpose.
inline void load_pairs8(const float* base, const int32_t* at, FH& first, FH& second) {
  __m256 r[4];
  for (int k = 0; k < 4; ++k) {
    // __m128i may alias the floats, so the 64-bit loads are well defined.
    const __m128 low =
        _mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(base + at[k])));
    const __m128 high =
        _mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(base + at[k + 4])));
    r[k] = _mm256_insertf128_ps(_mm256_castps128_ps256(low), high, 1);
  }
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]);  // r0[0] r1[0] r0[1] r1[1]
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]);
  first = FH{_mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0))};
  second = FH{_mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2))};
}

// Columns of `count` floats each, from a loader of eight lanes' rows.
template <int kCount, class LoadEight>
inline void load_lanes(Ints offset, Floats* columns, LoadEight load_eight) {
  alignas(kVectorBytes) int32_t at[kLanes];
  hn::Store(offset, DI(), at);
  if constexpr (kLanes == 8) {
    // Straight into the columns (FH is Floats here). Through an array of
    // their own, the face table's sixteen columns were copied by way of the
    // stack, and the larger code moved the link-time inliner's choices: the
    // path tracer's own code took 6-9 % longer (docs/performance.md).
    load_eight(at, columns);
  } else {
    FH low[kCount], high[kCount];
    load_eight(at, low);
    load_eight(at + 8, high);
    for (int k = 0; k < kCount; ++k) columns[k] = hn::Combine(DF(), high[k], low[k]);
  }
}

}  // namespace rows_detail

// Floats [first, first + 4 kHalves) of each lane's row into columns[0, 4
// kHalves); each row needs them readable.
template <int kHalves>
inline void load_columns(const float* base, Ints offset, int32_t first, Floats* columns) {
  rows_detail::load_lanes<4 * kHalves>(offset, columns, [&](const int32_t* at, rows_detail::FH* c) {
    rows_detail::load_columns8<kHalves>(base, at, first, c);
  });
}

// Three floats per row (a table of glm::vec3 or glm::uvec3, lane i's at
// base + offset[i]).
inline V3 load_rows3(const float* base, Ints offset) {
  Floats columns[3];
  rows_detail::load_lanes<3>(offset, columns, [&](const int32_t* at, rows_detail::FH* c) {
    rows_detail::load_rows3_8(base, at, c);
  });
  return {columns[0], columns[1], columns[2]};
}

// table[index[i]] for each lane: one load and a broadcast where every lane
// asks for the same entry (a per-light table in a loop over the lights), a
// gather otherwise.
template <class T>
inline hn::Vec<hn::FixedTag<T, kLanes>> lookup(const T* table, Ints index) {
  const hn::FixedTag<T, kLanes> d;
  const int32_t first = hn::GetLane(index);
  if (hn::AllTrue(DI(), hn::Eq(index, hn::Set(DI(), first)))) return hn::Set(d, table[first]);
  return hn::GatherIndex(d, table, index);
}

// Floats offset[i] and offset[i] + 1 of a table for each lane, as two vectors.
inline void load_pairs(const float* base, Ints offset, Floats& first, Floats& second) {
  Floats columns[2];
  rows_detail::load_lanes<2>(offset, columns, [&](const int32_t* at, rows_detail::FH* c) {
    rows_detail::load_pairs8(base, at, c[0], c[1]);
  });
  first = columns[0];
  second = columns[1];
}

// kLanes glm::vec3 in and out of SoA form.
inline V3 load3(const glm::vec3* v) {
  alignas(kVectorBytes) float x[kLanes], y[kLanes], z[kLanes];
  for (int i = 0; i < kLanes; ++i) {
    x[i] = v[i].x;
    y[i] = v[i].y;
    z[i] = v[i].z;
  }
  return {hn::Load(DF(), x), hn::Load(DF(), y), hn::Load(DF(), z)};
}
inline void store3(const V3& v, glm::vec3* out) {
  alignas(kVectorBytes) float x[kLanes], y[kLanes], z[kLanes];
  hn::Store(v.x, DF(), x);
  hn::Store(v.y, DF(), y);
  hn::Store(v.z, DF(), z);
  for (int i = 0; i < kLanes; ++i) out[i] = {x[i], y[i], z[i]};
}

}  // namespace dtracer::simd
