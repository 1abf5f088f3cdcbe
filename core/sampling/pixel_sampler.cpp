#include "core/sampling/pixel_sampler.h"

#include <array>
#include <utility>

#include "core/sampling/pixel_sampler_simd.h"

namespace dtracer {
namespace {

using namespace simd;
// The 64-bit hashes run on two vectors of half the lanes each.
using DU64 = hn::FixedTag<uint64_t, kLanes / 2>;
using U64 = hn::Vec<DU64>;

// The low 64 bits of a * b: one instruction on AVX-512 (DQ), on AVX2
// lo*lo + (hi*lo + lo*hi) << 32.
U64 multiply(U64 a, uint64_t b) {
  const DU64 d;
  if constexpr (HWY_TARGET == HWY_AVX3) return hn::Mul(a, hn::Set(d, b));
  const DU du;
  const U64 vb = hn::Set(d, b);
  const auto low_halves = [&](U64 x) { return hn::BitCast(du, x); };
  const U64 cross = hn::MulEven(low_halves(hn::ShiftRight<32>(a)), low_halves(vb)) +
                    hn::MulEven(low_halves(a), low_halves(hn::ShiftRight<32>(vb)));
  return hn::MulEven(low_halves(a), low_halves(vb)) + hn::ShiftLeft<32>(cross);
}

// mix_bits (rng.h) on four lanes.
U64 mix_bits(U64 v) {
  v = hn::Xor(v, hn::ShiftRight<30>(v));
  v = multiply(v, 0xbf58476d1ce4e5b9ull);
  v = hn::Xor(v, hn::ShiftRight<27>(v));
  v = multiply(v, 0x94d049bb133111ebull);
  return hn::Xor(v, hn::ShiftRight<31>(v));
}

// kLanes 64-bit hashes (the lower half of the lanes, the upper half) as
// their low and high 32-bit words.
Uints low_words(U64 lanes_low, U64 lanes_high) {
  return hn::ConcatEven(DU(), hn::BitCast(DU(), lanes_high), hn::BitCast(DU(), lanes_low));
}
Uints high_words(U64 lanes_low, U64 lanes_high) {
  return hn::ConcatOdd(DU(), hn::BitCast(DU(), lanes_high), hn::BitCast(DU(), lanes_low));
}

// The bytes of each word in reverse order, then the bits of each byte
// reversed by two nibble look-ups (a nibble's reversal moves it to the other
// half of its byte).
Uints reverse_bits(Uints v) {
  const hn::FixedTag<uint8_t, kVectorBytes> d8;
  // Each table is one 16-byte pattern per 128-bit block (TableLookupBytes
  // looks up within blocks).
  static constexpr auto per_block = [](const std::array<uint8_t, 16>& pattern) {
    std::array<uint8_t, kVectorBytes> table{};
    for (size_t i = 0; i < table.size(); ++i) table[i] = pattern[i % 16];
    return table;
  };
  alignas(kVectorBytes) static constexpr std::array<uint8_t, kVectorBytes> kByteSwap =
      per_block({3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12});
  // Nibble n reversed, in the high half (from the low nibble) or the low half.
  alignas(kVectorBytes) static constexpr std::array<uint8_t, kVectorBytes> kToHigh =
      per_block({0x00, 0x80, 0x40, 0xc0, 0x20, 0xa0, 0x60, 0xe0, 0x10, 0x90, 0x50, 0xd0, 0x30, 0xb0,
                 0x70, 0xf0});
  alignas(kVectorBytes) static constexpr std::array<uint8_t, kVectorBytes> kToLow =
      per_block({0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xf});
  const auto bytes = hn::TableLookupBytes(hn::BitCast(d8, v), hn::Load(d8, kByteSwap.data()));
  const auto nibble = hn::Set(d8, uint8_t{0x0f});
  const auto low = hn::And(bytes, nibble);
  const auto high = hn::BitCast(
      d8, hn::And(hn::ShiftRight<4>(hn::BitCast(DU(), bytes)), hn::Set(DU(), 0x0f0f0f0fu)));
  return hn::BitCast(DU(), hn::Or(hn::TableLookupBytes(hn::Load(d8, kToHigh.data()), low),
                                  hn::TableLookupBytes(hn::Load(d8, kToLow.data()), high)));
}

// A random permutation of 32-bit words in which each bit depends only on
// itself and the bits below it (Laine-Karras; the constants are Vegdahl's
// 2021 improvement). On bit-reversed values that is Owen's nested uniform
// scramble: a digit's flip depends on the digits before it.
Uints laine_karras_permutation(Uints v, Uints seed) {
  const DU du;
  v = hn::Xor(v, v * hn::Set(du, 0x3d20adeau));
  v = v + seed;
  v = v * hn::Or(hn::ShiftRight<16>(seed), hn::Set(du, 1u));
  v = hn::Xor(v, v * hn::Set(du, 0x05526c56u));
  return hn::Xor(v, v * hn::Set(du, 0x53a22864u));
}

// Sobol's second dimension, bit-reversed, without tables: its direction
// numbers are Pascal's triangle mod 2, so by Lucas' theorem bit j of the
// reversed value is the XOR of the index bits k whose positions are
// supersets of j's. That sum over supersets takes one shift, mask and XOR
// per bit of the position (five).
Uints reversed_sobol_dimension1(Uints index) {
  const auto fold = [](Uints y, int shift, uint32_t mask) {
    return hn::Xor(y, hn::And(hn::ShiftRightSame(y, shift), hn::Set(DU(), mask)));
  };
  index = fold(index, 1, 0x55555555u);
  index = fold(index, 2, 0x33333333u);
  index = fold(index, 4, 0x0f0f0f0fu);
  index = fold(index, 8, 0x00ff00ffu);
  return fold(index, 16, 0x0000ffffu);
}

// 24 bits as a [0, 1) float (exact: below 2^24, the int conversion rounds nothing).
Floats to_unit(Uints v) {
  return hn::ConvertTo(DF(), hn::BitCast(DI(), hn::ShiftRight<8>(v))) * splat(0x1p-24f);
}

// A multiplicative hash of v: its high bits depend on all of v's.
Uints round_hash(Uints v, uint32_t multiplier) {
  v = v * hn::Set(DU(), multiplier);
  return hn::Xor(v, hn::ShiftRight<15>(v)) * hn::Set(DU(), 0x2c1b3c6du);
}

// A keyed permutation of [0, 2^bits): a six-round Feistel network over the
// index's low and high halves (unbalanced for odd bits), each round xoring a
// hash of one half (and the key) into the other; a run of two swaps by a
// hashed bit of the key. Unlike Kensler's permutation (Correlated
// Multi-Jittered Sampling, 2013), whose masked steps barely mix a few bits
// (on four bits, samples 2i and 2i+1 were in the same half of a pair 56 % of
// the time instead of 47 %), every bit of the key moves every run's order:
// tested in pixel_sampler_test.cpp.
Uints keyed_permutation(Uints i, int bits, Uints key) {
  static constexpr uint32_t kRound[6] = {0x9e3779b9u, 0x85ebca6bu, 0xc2b2ae35u,
                                         0x27d4eb2fu, 0x165667b1u, 0xd3a2646du};
  int low_bits = bits / 2, high_bits = bits - low_bits;
  if (low_bits == 0) return hn::Xor(i, hn::ShiftRight<31>(round_hash(key, kRound[0])));
  for (const uint32_t round : kRound) {
    const Uints low = hn::And(i, hn::Set(DU(), (1u << low_bits) - 1u));
    Uints high = hn::ShiftRightSame(i, low_bits);
    const Uints x = round_hash(hn::Xor(low, key), round);
    high = hn::Xor(high, hn::ShiftRightSame(x, 32 - high_bits));
    i = hn::Or(hn::ShiftLeftSame(low, high_bits), high);  // the halves swap places
    std::swap(low_bits, high_bits);
    key = hn::RotateRight<7>(key);
  }
  return i;
}

// The place of a sample (given bit-reversed) in one dimension pair's order:
// Burley's nested shuffle, then, within its aligned run of 2^shuffle_bits
// (SampleSequence), a permutation of the run hashed from the run's number.
Uints shuffled_index(Uints reversed_index, Uints shuffle_seed, uint32_t shuffle_bits) {
  const Uints nested = reverse_bits(laine_karras_permutation(reversed_index, shuffle_seed));
  if (shuffle_bits == 0) return nested;
  const int bits = static_cast<int>(shuffle_bits);
  const Uints mask = hn::Set(DU(), (1u << bits) - 1u);
  const Uints sample = reverse_bits(reversed_index);
  const Uints run_key =
      hn::Xor(shuffle_seed, hn::ShiftRightSame(sample, bits) * hn::Set(DU(), 0x9e3779b9u));
  return hn::Or(hn::AndNot(mask, nested), keyed_permutation(hn::And(sample, mask), bits, run_key));
}

// Owen's scramble of a Sobol value given bit-reversed.
Floats owen_scrambled(Uints reversed_value, Uints seed) {
  return to_unit(reverse_bits(laine_karras_permutation(reversed_value, seed)));
}

}  // namespace

// One lane of the vector lookup the draws use.
uint32_t reversed_sobol_dimension1(uint32_t index) {
  return hn::GetLane(reversed_sobol_dimension1(hn::Set(DU(), index)));
}

namespace {

// Draw d (counted from 1) of a sample hashes (pixel key, d). Within the
// stratified draws that hash seeds the sample's place in a shuffled order
// (Owen scrambling of its index, Burley's shuffle, which maps each aligned
// block of 2^k indices onto another, so the first 2^k samples are still a
// net; then shuffled_index's permutation within runs) and each axis's
// scramble; past them, a second hash with the sample index gives the pair.
//
// One pair of each lane of `draws`, whose draw hashes `key` (two halves of
// the lanes) at `dimension`; the other lanes get (0, 0).
void draw_pair(U64 key_low, U64 key_high, Uints dimension, Uints reversed_index,
               uint32_t shuffle_bits, Mask draws, Floats& u, Floats& v) {
  const DU du;
  const DU64 d64;
  const hn::FixedTag<uint32_t, kLanes / 2> half;
  u = v = zero();
  if (!simd::any(draws)) return;
  const U64 hash_low = mix_bits(key_low);
  const U64 hash_high = mix_bits(key_high);
  const Mask stratified = hn::RebindMask(
      DF(), hn::Lt(hn::BitCast(DI(), dimension),
                   hn::Set(DI(), static_cast<int32_t>(PixelSampler::kStratifiedDraws))));
  if (simd::any(hn::And(draws, stratified))) {
    const Uints shuffle_seed = low_words(hash_low, hash_high);
    const Uints x_seed = high_words(hash_low, hash_high);
    const Uints y_seed = x_seed * hn::Set(du, 0x9e3779b9u) + hn::Set(du, 0x7f4a7c15u);
    const Uints index = shuffled_index(reversed_index, shuffle_seed, shuffle_bits);
    u = owen_scrambled(index, x_seed);
    v = owen_scrambled(reversed_sobol_dimension1(index), y_seed);
  }
  if (simd::any(hn::AndNot(stratified, draws))) {
    const U64 independent_low =
        mix_bits(hn::Xor(hash_low, hn::PromoteTo(d64, hn::LowerHalf(half, reversed_index))));
    const U64 independent_high =
        mix_bits(hn::Xor(hash_high, hn::PromoteTo(d64, hn::UpperHalf(half, reversed_index))));
    u = select(stratified, u, to_unit(low_words(independent_low, independent_high)));
    v = select(stratified, v, to_unit(high_words(independent_low, independent_high)));
  }
  u = select_zero(draws, u);
  v = select_zero(draws, v);
}

// The drawing lanes' keys and dimensions, one draw on: the mask widened to
// 64 bits (sign extension) selects the key's golden step.
void advance(U64& key_low, U64& key_high, Uints& dimension, Mask draws) {
  const hn::FixedTag<int64_t, kLanes / 2> di64;
  const hn::FixedTag<int32_t, kLanes / 2> half_di;
  const DU64 d64;
  const Ints drawing = hn::VecFromMask(DI(), hn::RebindMask(DI(), draws));
  const U64 golden = hn::Set(d64, PixelSamplerLanes::kGolden);
  const auto step = [&](auto half_mask) {
    return hn::And(hn::BitCast(d64, hn::PromoteTo(di64, half_mask)), golden);
  };
  key_low = key_low + step(hn::LowerHalf(half_di, drawing));
  key_high = key_high + step(hn::UpperHalf(half_di, drawing));
  dimension = hn::IfThenElse(hn::RebindMask(DU(), draws), dimension + hn::Set(DU(), 1u), dimension);
}

}  // namespace

// Both pairs' keys are known before either is hashed, so the two hash chains
// run side by side (each alone is bound by its latency).
void PixelSamplerLanes::two_uniform2(State& s, Mask first, Mask second, Floats& u1, Floats& v1,
                                     Floats& u2, Floats& v2) {
  const DU64 d64;
  const Uints reversed_index = hn::Load(DU(), s.reversed_index);
  U64 key_low = hn::Load(d64, s.draw_key), key_high = hn::Load(d64, s.draw_key + kLanes / 2);
  Uints dimension = hn::Load(DU(), s.dimension);
  const U64 first_low = key_low, first_high = key_high;
  const Uints first_dimension = dimension;
  advance(key_low, key_high, dimension, first);
  draw_pair(first_low, first_high, first_dimension, reversed_index, s.shuffle_bits, first, u1, v1);
  draw_pair(key_low, key_high, dimension, reversed_index, s.shuffle_bits, second, u2, v2);
  advance(key_low, key_high, dimension, second);
  hn::Store(key_low, d64, s.draw_key);
  hn::Store(key_high, d64, s.draw_key + kLanes / 2);
  hn::Store(dimension, DU(), s.dimension);
}

void PixelSamplerLanes::uniform2(State& s, Mask draws, Floats& u, Floats& v) {
  Floats none_u, none_v;
  two_uniform2(s, draws, no_lanes(), u, v, none_u, none_v);
}

glm::vec2 PixelSampler::uniform2() {
  PixelSamplerLanes::State s;
  PixelSamplerLanes::set_lane(s, 0, *this);
  Floats u, v;
  PixelSamplerLanes::uniform2(s, hn::FirstN(DF(), 1), u, v);
  dimension_ = s.dimension[0];
  return {lane(u, 0), lane(v, 0)};
}

void PixelSampler::first_pairs(const SampleSequence& sequence, const Batch<uint32_t>& x,
                               const Batch<uint32_t>& y, const Batch<uint32_t>& sample,
                               Batch<PixelSampler>& samplers, Batch<float>& u, Batch<float>& v) {
  for (int i = 0; i < kBatch; ++i) samplers[i] = PixelSampler(sequence, x[i], y[i], sample[i]);
  PixelSamplerLanes::State s = PixelSamplerLanes::load(samplers);
  Floats first_u, first_v;
  PixelSamplerLanes::uniform2(s, all_lanes(), first_u, first_v);
  hn::StoreU(first_u, DF(), u.data());
  hn::StoreU(first_v, DF(), v.data());
  for (int i = 0; i < kBatch; ++i) samplers[i].dimension_ = s.dimension[i];
}

}  // namespace dtracer
