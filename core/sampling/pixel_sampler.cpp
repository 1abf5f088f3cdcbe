#include "core/sampling/pixel_sampler.h"

#include <array>

namespace dtracer {
namespace {

// reversed_sobol_dimension1 one index byte at a time: entry [k][b] is the XOR of the
// direction numbers of the bits set in byte b at byte position k.
using ByteTables = std::array<std::array<uint32_t, 256>, 4>;

constexpr uint32_t constexpr_reverse(uint32_t v) {
  uint32_t r = 0;
  for (int bit = 0; bit < 32; ++bit) r |= ((v >> bit) & 1u) << (31 - bit);
  return r;
}

constexpr ByteTables make_byte_tables() {
  std::array<uint32_t, 32> direction{};
  direction[0] = 0x80000000u;
  for (int k = 1; k < 32; ++k) direction[k] = direction[k - 1] ^ (direction[k - 1] >> 1);
  ByteTables tables{};
  for (int position = 0; position < 4; ++position) {
    for (uint32_t byte = 0; byte < 256; ++byte) {
      uint32_t v = 0;
      for (int bit = 0; bit < 8; ++bit) {
        if (byte & (1u << bit)) v ^= direction[position * 8 + bit];
      }
      tables[position][byte] = constexpr_reverse(v);
    }
  }
  return tables;
}

constexpr ByteTables kReversedSobol1 = make_byte_tables();

}  // namespace

uint32_t reversed_sobol_dimension1(uint32_t index) {
  const ByteTables& t = kReversedSobol1;
  return t[0][index & 0xffu] ^ t[1][(index >> 8) & 0xffu] ^ t[2][(index >> 16) & 0xffu] ^
         t[3][index >> 24];
}

// Each loop is one step of the constructor and uniform2() for all lanes, so
// each vectorizes on its own (the 64-bit hashes too) and the lanes' numbers
// are those of the scalar code: the same integer and float operations.
void PixelSampler::first_pairs(uint64_t frame_seed, const Batch<uint32_t>& x,
                               const Batch<uint32_t>& y, const Batch<uint32_t>& sample,
                               Batch<PixelSampler>& samplers, Batch<float>& u, Batch<float>& v) {
  Batch<uint64_t> key;
  Batch<uint32_t> reversed_index, index, shuffle_seed, x_seed, y_seed;
  for (int i = 0; i < kBatch; ++i) key[i] = pixel_key(frame_seed, x[i], y[i]);
  for (int i = 0; i < kBatch; ++i) reversed_index[i] = reverse_bits(sample[i]);
  for (int i = 0; i < kBatch; ++i) {
    const Seeds seeds = dimension_seeds(key[i], 1);
    shuffle_seed[i] = seeds.shuffle;
    x_seed[i] = seeds.x;
    y_seed[i] = seeds.y;
  }
  for (int i = 0; i < kBatch; ++i) index[i] = shuffled_index(reversed_index[i], shuffle_seed[i]);
  for (int i = 0; i < kBatch; ++i) u[i] = owen_scrambled(index[i], x_seed[i]);
  for (int i = 0; i < kBatch; ++i) {
    v[i] = owen_scrambled(reversed_sobol_dimension1(index[i]), y_seed[i]);
  }
  for (int i = 0; i < kBatch; ++i) {
    samplers[i].pixel_key_ = key[i];
    samplers[i].reversed_index_ = reversed_index[i];
    samplers[i].dimension_ = 1;
  }
}

}  // namespace dtracer
