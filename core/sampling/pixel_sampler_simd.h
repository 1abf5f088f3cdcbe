// PixelSampler's draws for kLanes samplers at once, in the kernel's vectors:
// the one implementation (PixelSampler::uniform2 and first_pairs run it, on
// one lane and on all). The 64-bit hashes take three 32-bit multiplies
// each on AVX2 (which has no 64-bit one), so the per-draw key is kept as a running
// sum and a pass computes only the kind of pair (stratified or independent)
// some lane of it draws. Only for translation units built for the kernel's
// target (core/sampling, core/render).
#pragma once

#include <cassert>

#include "core/sampling/pixel_sampler.h"
#include "core/sampling/simd.h"

namespace dtracer {

struct PixelSamplerLanes {
  // kLanes samplers as structure of arrays.
  struct State {
    // What the next draw d hashes: pixel key + d x golden ratio (mod 2^64),
    // advanced by one addition per draw instead of a multiply.
    alignas(simd::kVectorBytes) uint64_t draw_key[simd::kLanes];
    alignas(simd::kVectorBytes) uint32_t reversed_index[simd::kLanes];
    alignas(simd::kVectorBytes) uint32_t dimension[simd::kLanes];
    uint32_t shuffle_bits = 0;  // the frame's, the same in every lane
  };
  static constexpr uint64_t kGolden = 0x9e3779b97f4a7c15ull;
  static void set_lane(State& s, int lane, const PixelSampler& sampler) {
    s.draw_key[lane] = sampler.pixel_key_ + (uint64_t{sampler.dimension_} + 1) * kGolden;
    s.reversed_index[lane] = sampler.reversed_index_;
    s.dimension[lane] = sampler.dimension_;
    // One frame's samplers: a lane of another sequence would draw in this one's runs.
    assert(lane == 0 || s.shuffle_bits == sampler.shuffle_bits_);
    s.shuffle_bits = sampler.shuffle_bits_;
  }
  static State load(const PixelSampler::Batch<PixelSampler>& samplers) {
    State s;
    for (int i = 0; i < simd::kLanes; ++i) set_lane(s, i, samplers[i]);
    return s;
  }
  // The next pair of each lane of `draws`, which then moves to its next
  // dimension; the other lanes get (0, 0) and stay.
  static void uniform2(State& s, simd::Mask draws, simd::Floats& u, simd::Floats& v);
  // Two such pairs in a row, in one pass: what uniform2 with `first`, then
  // with `second`, gives.
  static void two_uniform2(State& s, simd::Mask first, simd::Mask second, simd::Floats& u1,
                           simd::Floats& v1, simd::Floats& u2, simd::Floats& v2);
};

}  // namespace dtracer
