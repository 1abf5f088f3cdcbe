// PixelSampler's draws for eight samplers at once, in the kernel's vectors:
// the one implementation (PixelSampler::uniform2 and first_pairs run it, on
// one lane and on eight). The 64-bit hashes take three 32-bit multiplies
// each (AVX2 has no 64-bit one). Only for translation units built for the
// kernel's target (core/sampling, core/render).
#pragma once

#include "core/sampling/pixel_sampler.h"
#include "core/sampling/simd.h"

namespace dtracer {

struct PixelSamplerLanes {
  // Eight samplers as structure of arrays.
  struct State {
    alignas(32) uint64_t key[simd::kLanes];
    alignas(32) uint32_t reversed_index[simd::kLanes];
    alignas(32) uint32_t dimension[simd::kLanes];
  };
  static State load(const PixelSampler::Batch<PixelSampler>& samplers) {
    State s;
    for (int i = 0; i < simd::kLanes; ++i) {
      s.key[i] = samplers[i].pixel_key_;
      s.reversed_index[i] = samplers[i].reversed_index_;
      s.dimension[i] = samplers[i].dimension_;
    }
    return s;
  }
  // The next pair of each lane of `draws`, which then moves to its next
  // dimension; the other lanes get (0, 0) and stay.
  static void uniform2(State& s, simd::M8 draws, simd::F8& u, simd::F8& v);
};

}  // namespace dtracer
