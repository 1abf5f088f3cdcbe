// The random numbers of one camera sample: an Owen-scrambled, shuffled
// Sobol sequence per pixel (Burley 2020, "Practical Hash-based Owen
// Scrambling"), padded: each of a sample's first draws is its own 1-D or
// 2-D Sobol (0,2)-sequence, scrambled and shuffled with a hash of (frame
// seed, pixel, draw). So the first 2^k samples of a pixel stratify each
// such pair into every 2^a x 2^(k-a) grid (pixel position, light point,
// lobe direction), any count of samples is a good prefix (the adaptive
// sampler stops anywhere), and each number still depends only on (seed,
// pixel, sample index, dimension): replayable, and the same whoever
// renders it. Later draws are independent hashes of the same key.
//
// Measured against independent pcg32 streams in docs/performance.md.
#pragma once

#include <array>
#include <cstdint>
#include <glm/vec2.hpp>

#include "core/sampling/rng.h"

namespace dtracer {

// Which sequence a frame's samples take. Burley's shuffle keeps every
// aligned run of 2^k samples of one dimension pair together in every other
// pair, so that any prefix of 2^k samples is a net in each; the price is
// that samples 2i and 2i+1 (and 4i..4i+3, ...) are partners in every pair,
// and their correlation costs variance. Within aligned runs of
// 2^shuffle_bits samples each pair instead takes the run's points in an
// order of its own (a keyed permutation), as Mitsuba's samplers do with a
// frame's whole count; runs stay nets, so whole runs lose nothing. 0 keeps
// Burley's shuffle, for frames whose pixels stop anywhere (render.h's
// sample_sequence decides; the MSE it gains, 0.4-3.8 %, is in
// docs/performance.md).
struct SampleSequence {
  // A frame seed alone is Burley's order (what tests and tools mostly draw).
  constexpr SampleSequence(uint64_t frame_seed = 0, uint32_t shuffle_bits = 0)
      : seed(frame_seed), shuffle_bits(shuffle_bits) {}
  uint64_t seed;
  uint32_t shuffle_bits;  // below 32
};

inline uint32_t reverse_bits(uint32_t v) {
  v = __builtin_bswap32(v);
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  return ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
}

// Sobol's second dimension (direction numbers v_k = v_{k-1} ^ (v_{k-1} >> 1)),
// bit-reversed: the form Owen scrambling takes. (The first dimension, van
// der Corput, is reverse_bits(index), so its reversed form is the index.)
uint32_t reversed_sobol_dimension1(uint32_t index);

class PixelSampler {
 public:
  // Draws (uniform or uniform2 calls) that are stratified; the rest are
  // independent. A path draws the pixel position, then per scattering event
  // one light point per area light and one (event, direction) pair, so with
  // one area light eight cover the first three events and a half; the first
  // event alone brings nearly all the gain: stratifying all of a five-event
  // path's draws changed MSE by under 1 % (docs/accuracy.md, "Roulette").
  static constexpr uint32_t kStratifiedDraws = 8;

  PixelSampler() = default;
  PixelSampler(const SampleSequence& sequence, uint32_t pixel_x, uint32_t pixel_y,
               uint32_t sample_index)
      : pixel_key_(pixel_key(sequence.seed, pixel_x, pixel_y)),
        reversed_index_(reverse_bits(sample_index)),
        shuffle_bits_(sequence.shuffle_bits) {}

  // A packet's samples' camera pairs at once (one a kernel lane, so eight or
  // sixteen: DTRACER_KERNEL_LANES): samplers[i] and (u[i], v[i]) are bit
  // for bit what PixelSampler(sequence, x[i], y[i], sample[i]) and its
  // first uniform2() give, drawn in vectors (pixel_sampler_simd.h): at 1 spp
  // every pixel draws this, and one sample at a time it cost about a tenth
  // of a Whitted frame (docs/performance.md).
  static constexpr int kBatch = DTRACER_KERNEL_LANES;
  template <class T>
  using Batch = std::array<T, kBatch>;
  static void first_pairs(const SampleSequence& sequence, const Batch<uint32_t>& x,
                          const Batch<uint32_t>& y, const Batch<uint32_t>& sample,
                          Batch<PixelSampler>& samplers, Batch<float>& u, Batch<float>& v);

  // The next two dimensions, as one stratified pair: one lane of
  // PixelSamplerLanes::uniform2, the kernel's draw.
  glm::vec2 uniform2();
  // Uniform in [0, 1), 24 bits: the next dimension (the first of its pair).
  float uniform() { return uniform2().x; }

 private:
  friend struct PixelSamplerLanes;  // the draws, a packet's lanes at once

  static uint64_t pixel_key(uint64_t frame_seed, uint32_t pixel_x, uint32_t pixel_y) {
    return mix_bits(frame_seed ^ mix_bits((uint64_t{pixel_y} << 32) | pixel_x));
  }

  uint64_t pixel_key_ = 0;
  uint32_t reversed_index_ = 0;  // the sample index, bit-reversed once
  uint32_t dimension_ = 0;       // draws so far
  uint32_t shuffle_bits_ = 0;    // SampleSequence's
};

}  // namespace dtracer
