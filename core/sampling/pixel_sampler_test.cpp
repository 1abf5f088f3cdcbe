#include "core/sampling/pixel_sampler.h"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <vector>

#include "tests/support/chi2.h"

namespace dtracer {
namespace {

[[maybe_unused]] const int kChi2Tests = chi2::register_tests(3);

// Where a [0,1) number falls among `cells` equal intervals.
uint32_t cell_of(float u, uint32_t cells) {
  return static_cast<uint32_t>(u * float(cells));
}

// The first 2^m samples of a pixel put exactly one point of every dimension
// pair into every elementary interval of area 2^-m (every 2^a x 2^(m-a)
// grid): Sobol's (0,m,2)-net property, which Owen scrambling and the
// shuffle keep, and so does a shuffle within runs of up to 2^m samples.
TEST(PixelSampler, FirstPowerOfTwoSamplesFormANetInEveryDimensionPair) {
  for (uint32_t m : {2u, 5u, 8u}) {
    const uint32_t n = 1u << m;
    for (uint32_t draw = 0; draw < PixelSampler::kStratifiedDraws * 3;
         ++draw) {  // the 1st, 2nd, ... uniform2 of each sample, for each of three runs
      const SampleSequence sequence(42, std::array{0u, m / 2, m}[draw % 3]);
      std::vector<glm::vec2> points;
      for (uint32_t s = 0; s < n; ++s) {
        PixelSampler sampler(sequence, 7, 9, s);
        for (uint32_t d = 0; d < draw / 3; ++d) sampler.uniform2();
        points.push_back(sampler.uniform2());
      }
      for (uint32_t a = 0; a <= m; ++a) {
        const uint32_t columns = 1u << a, rows = n / columns;
        std::vector<int> count(n, 0);
        for (const glm::vec2& p : points)
          ++count[cell_of(p.y, rows) * columns + cell_of(p.x, columns)];
        for (uint32_t c = 0; c < n; ++c) {
          ASSERT_EQ(count[c], 1) << "n " << n << " draw " << draw / 3 << " runs of 2^"
                                 << sequence.shuffle_bits << " grid " << columns << "x" << rows;
        }
      }
    }
  }
}

// A 1-D draw's first 2^m samples fill each of 2^m equal intervals once.
TEST(PixelSampler, OneDimensionalDrawsAreStratified) {
  const uint32_t n = 64;
  for (uint32_t draw = 0; draw < 4; ++draw) {
    std::vector<int> count(n, 0);
    for (uint32_t s = 0; s < n; ++s) {
      PixelSampler sampler(3, 100, 200, s);
      sampler.uniform2();  // the camera pair
      for (uint32_t d = 0; d < draw; ++d) sampler.uniform();
      ++count[cell_of(sampler.uniform(), n)];
    }
    for (uint32_t c = 0; c < n; ++c) ASSERT_EQ(count[c], 1) << "draw " << draw << " cell " << c;
  }
}

// Different dimension pairs of one sample are independent: within a pixel
// the x of draw 1 against the x of draw 2 (same Sobol dimension, different
// scrambles and shuffles) fills a grid uniformly; so do pixels against each
// other. Without the shuffle the pair would fill half the cells of a 2x2 grid.
TEST(PixelSampler, DimensionPairsAndPixelsAreDecorrelated) {
  const uint32_t n = 1024, cells = 8;
  std::vector<double> across_dims(cells * cells, 0.0), across_pixels(cells * cells, 0.0);
  for (uint32_t s = 0; s < n; ++s) {
    PixelSampler sampler(5, 17, 0, s);
    const float first = sampler.uniform2().x, second = sampler.uniform2().x;
    ++across_dims[cell_of(first, cells) * cells + cell_of(second, cells)];
  }
  for (uint32_t s = 0; s < n; ++s) {
    const float a = PixelSampler(5, 2 * s, 1, 0).uniform(),
                b = PixelSampler(5, 2 * s + 1, 1, 0).uniform();
    ++across_pixels[cell_of(a, cells) * cells + cell_of(b, cells)];
  }
  const std::vector<double> expected(cells * cells, double(n) / (cells * cells));
  chi2::expect_accepted(chi2::from_counts(across_dims, expected), "sampler: draw 1 x draw 2");
  chi2::expect_accepted(chi2::from_counts(across_pixels, expected), "sampler: pixel x neighbour");
}

// Burley's shuffle keeps samples 2i and 2i+1 partners in every dimension
// pair: always in opposite halves of a pair's first axis, as Sobol's points
// 2j and 2j+1 are. Within a run of 16 each pair orders the run's points on
// its own, so two samples are in opposite halves as often as two of the
// run's points taken at random: 8 times in 15.
TEST(PixelSampler, ARunsShuffleEndsThePartnersOfBurleysShuffle) {
  const uint32_t pixels = 512, run = 16;
  for (const uint32_t bits : {0u, 4u}) {
    for (uint32_t draw = 0; draw < 3; ++draw) {
      uint32_t opposite = 0, pairs = 0;
      for (uint32_t pixel = 0; pixel < pixels; ++pixel) {
        for (uint32_t s = 0; s < run; s += 2) {
          PixelSampler a(SampleSequence(6, bits), pixel, 1, s),
              b(SampleSequence(6, bits), pixel, 1, s + 1);
          for (uint32_t d = 0; d < draw; ++d) a.uniform2(), b.uniform2();
          opposite += (a.uniform2().x < 0.5f) != (b.uniform2().x < 0.5f);
          ++pairs;
        }
      }
      const double fraction = double(opposite) / pairs;
      if (bits == 0) {
        EXPECT_EQ(opposite, pairs) << "draw " << draw;
      } else {
        EXPECT_NEAR(fraction, 8.0 / 15.0, 0.04) << "draw " << draw;  // 5 sigma of 4096 pairs
      }
    }
  }
}

// What the runs are for: each dimension pair orders a run on its own, so
// whether a sample falls in the same half of two pairs' first axes says
// nothing about another run's samples. Over the runs after a pixel's first,
// a sample's relation matches the first sample's half the time, for runs of
// 2 (the width whose Feistel network has no halves) to 16.
TEST(PixelSampler, RunsOrderEachDimensionPairOnItsOwn) {
  for (const uint32_t bits : {1u, 2u, 3u, 4u}) {
    const uint32_t run = 1u << bits, n = 8 * run;
    uint32_t same = 0, compared = 0;
    for (uint32_t pixel = 0; pixel < 1000; ++pixel) {
      const auto relation = [&](uint32_t s) {
        PixelSampler sampler(SampleSequence(6, bits), pixel, 3, s);
        const bool first = sampler.uniform2().x < 0.5f;
        return first != (sampler.uniform2().x < 0.5f);
      };
      const bool reference = relation(0);
      for (uint32_t s = run; s < n; ++s, ++compared) same += relation(s) == reference;
    }
    EXPECT_NEAR(double(same) / compared, 0.5, 0.03) << "runs of " << run;
  }
}

// Past the stratified draws the numbers are still uniform (no net: nothing
// to assert but the histogram).
TEST(PixelSampler, DrawsPastTheStratifiedOnesAreUniform) {
  const uint32_t n = 4096, cells = 64;
  std::vector<double> count(cells, 0.0);
  for (uint32_t s = 0; s < n; ++s) {
    PixelSampler sampler(8, 3, 4, s);
    for (uint32_t d = 0; d < PixelSampler::kStratifiedDraws + 2; ++d) sampler.uniform();
    ++count[cell_of(sampler.uniform2().y, cells)];
  }
  chi2::expect_accepted(chi2::from_counts(count, std::vector<double>(cells, double(n) / cells)),
                        "sampler: a late draw");
}

TEST(PixelSampler, ReplaysTheSameSampleAndStaysInTheUnitInterval) {
  PixelSampler a(9, 1, 2, 3), b(9, 1, 2, 3);
  for (int d = 0; d < 200; ++d) {
    const glm::vec2 u = a.uniform2();
    ASSERT_EQ(u, b.uniform2());
    ASSERT_GE(u.x, 0.0f);
    ASSERT_LT(u.x, 1.0f);
    ASSERT_GE(u.y, 0.0f);
    ASSERT_LT(u.y, 1.0f);
  }
  EXPECT_NE(PixelSampler(9, 1, 2, 3).uniform(), PixelSampler(10, 1, 2, 3).uniform());
  EXPECT_NE(PixelSampler(9, 1, 2, 3).uniform(), PixelSampler(9, 2, 1, 3).uniform());
}

// The draws are the kernel's vectors (pixel_sampler_simd.h). They give the
// numbers the scalar sampler gave before them, pinned here as a digest of
// 1024 samples' first 15 draws (stratified and independent); a render's
// bits depend on them.
TEST(PixelSampler, DrawsThePinnedNumbers) {
  uint64_t digest = 0;
  for (uint32_t sample = 0; sample < 64; ++sample) {
    for (uint32_t pixel = 0; pixel < 16; ++pixel) {
      PixelSampler s(12345, pixel, 3 * pixel + 1, sample);
      for (int d = 0; d < 14; ++d) {
        const glm::vec2 u = s.uniform2();
        uint32_t a, b;
        std::memcpy(&a, &u.x, 4);
        std::memcpy(&b, &u.y, 4);
        digest = mix_bits(digest ^ ((uint64_t{a} << 32) | b));
      }
      const float w = s.uniform();
      uint32_t c;
      std::memcpy(&c, &w, 4);
      digest = mix_bits(digest ^ c);
    }
  }
  EXPECT_EQ(digest, 0x0929d72ad92d979cull);
}

// Eight lanes at once give each lane what its sampler gives alone.
TEST(PixelSampler, FirstPairsOfEightLanesAreEachLanesOwn) {
  PixelSampler::Batch<uint32_t> x, y, sample;
  for (uint32_t lane = 0; lane < PixelSampler::kBatch; ++lane) {
    x[lane] = 5 * lane;
    y[lane] = 100 - lane;
    sample[lane] = lane * lane;
  }
  PixelSampler::Batch<PixelSampler> samplers;
  PixelSampler::Batch<float> u, v;
  PixelSampler::first_pairs(3, x, y, sample, samplers, u, v);
  for (uint32_t lane = 0; lane < PixelSampler::kBatch; ++lane) {
    PixelSampler alone(3, x[lane], y[lane], sample[lane]);
    const glm::vec2 first = alone.uniform2();
    EXPECT_EQ(u[lane], first.x) << lane;
    EXPECT_EQ(v[lane], first.y) << lane;
    for (int d = 0; d < 10; ++d) ASSERT_EQ(samplers[lane].uniform2(), alone.uniform2()) << lane;
  }
}

// The sum over supersets gives the generator matrix's product bit for bit.
TEST(PixelSampler, SobolSecondDimensionMatchesItsDirectionNumbers) {
  const auto check = [](uint32_t index) {
    uint32_t want = 0, direction = 0x80000000u;
    for (uint32_t i = index; i != 0; i >>= 1, direction ^= direction >> 1) {
      if (i & 1u) want ^= direction;
    }
    EXPECT_EQ(reversed_sobol_dimension1(index), reverse_bits(want)) << index;
  };
  for (uint32_t index : {0u, 1u, 2u, 3u, 255u, 256u, 65535u, 0x12345678u, 0xffffffffu})
    check(index);
  for (uint32_t k = 0; k < 4096; ++k) check(k * 0x9e3779b9u);  // spread over all 32 bits
  EXPECT_EQ(reverse_bits(reversed_sobol_dimension1(1)), 0x80000000u);
  EXPECT_EQ(reverse_bits(reversed_sobol_dimension1(2)), 0xc0000000u);  // 0.75
  EXPECT_EQ(reverse_bits(reversed_sobol_dimension1(3)), 0x40000000u);  // 0.25
}

}  // namespace
}  // namespace dtracer
