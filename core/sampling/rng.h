// Random numbers that depend only on (frame seed, pixel, sample index,
// dimension): any sample can be replayed, and an image does not depend on
// how many clients render it or which client renders which block.
#pragma once

#include <cstdint>

#include <glm/vec2.hpp>
#include <pcg_random.hpp>

namespace dtracer {

// SplitMix64 finalizer: decorrelates nearby keys (adjacent pixels, seeds).
inline uint64_t mix_bits(uint64_t v) {
  v ^= v >> 30;
  v *= 0xbf58476d1ce4e5b9ull;
  v ^= v >> 27;
  v *= 0x94d049bb133111ebull;
  v ^= v >> 31;
  return v;
}

// One pcg32 stream per (seed, pixel, sample); successive calls are the
// sample's successive dimensions.
class SampleRng {
 public:
  SampleRng() = default;
  SampleRng(uint64_t frame_seed, uint32_t pixel_x, uint32_t pixel_y, uint32_t sample_index)
      : engine_(mix_bits(frame_seed ^ mix_bits((uint64_t{pixel_y} << 32) | pixel_x)),
                mix_bits(frame_seed + sample_index)) {}

  // Uniform in [0, 1): 24 random bits, so 1 - 2^-24 is the largest value.
  float uniform() { return static_cast<float>(engine_() >> 8) * 0x1p-24f; }
  glm::vec2 uniform2() {
    const float a = uniform();
    return {a, uniform()};
  }

 private:
  pcg32 engine_{0u, 0u};
};

}  // namespace dtracer
