// Embree traces with its AVX-512 kernels where the CPU has them and with its
// AVX2 ones elsewhere, and their hits differ in the last bits, so a farm that
// mixes such nodes renders a frame whose blocks differ from one node's by
// that much. This keeps it float noise (measured: docs/performance.md, "One
// target"). Only a CPU with both kernels can run it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "tests/support/test_render.h"

namespace dtracer {
namespace {

// The frame of a repo scene as one client on `device` renders it.
FrameImage render_on(const EmbreeDevice& device, const Scene& scene, const RenderParams& p) {
  ClientSession session(device, scene, test::init_info(p));
  return test::render_frame(session, p);
}

// A Whitted pixel within 1e-5 of itself, a path-traced one within that or a
// tenth of its standard error (where a path takes another turn), the frame's
// mean within 1e-6, and some pixel different.
TEST(EmbreeKernels, Avx512AndAvx2RenderTheSameImageWithinFloatNoise) {
  // Embree's AVX-512 kernels need all five.
  if (!(__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
        __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512vl"))) {
    GTEST_SKIP() << "no AVX-512: Embree has one kernel here";
  }
  const EmbreeDevice native, avx2("avx2");
  struct Case {
    std::string scene;
    Algorithm algorithm;
    uint32_t spp;
  };
  for (const Case& c :
       {Case{"whitted", Algorithm::kRayTracing, 1}, Case{"cornell", Algorithm::kPathTracing, 16},
        Case{"furnace", Algorithm::kPathTracing, 16}}) {
    const Scene scene = test::load_repo_scene(c.scene);
    RenderParams p = test::small_frame(scene, c.spp);
    p.algorithm = c.algorithm;
    const FrameImage a = render_on(native, scene, p);
    const FrameImage b = render_on(avx2, scene, p);
    ASSERT_EQ(a.samples(), b.samples()) << c.scene;
    double sum_a = 0.0, sum_b = 0.0, worst_sigmas = 0.0;
    size_t unequal = 0;
    for (size_t pixel = 0; pixel < a.samples().size(); ++pixel) {
      double difference = 0.0, size = 0.0;
      for (size_t i = 3 * pixel; i < 3 * pixel + 3; ++i) {
        difference += std::abs(a.rgb()[i] - b.rgb()[i]);
        size += std::abs(a.rgb()[i]);
        sum_a += a.rgb()[i];
        sum_b += b.rgb()[i];
      }
      unequal += difference > 0.0 ? 1 : 0;
      if (difference <= 1e-5 * size) continue;
      const double variance = std::max(a.variance()[pixel], b.variance()[pixel]);
      ASSERT_GT(variance, 0.0) << c.scene << " pixel " << pixel << ": " << difference
                               << " apart, without noise";
      worst_sigmas = std::max(worst_sigmas, difference / std::sqrt(variance));
    }
    EXPECT_LE(worst_sigmas, 0.1) << c.scene;
    EXPECT_NEAR(sum_a, sum_b, 1e-6 * sum_a) << c.scene;
    // If no pixel differed the two devices ran the same kernels: then this
    // test would check nothing, and the comment above would be wrong.
    EXPECT_GT(unequal, 0u) << c.scene << ": the two kernels gave the same bits";
  }
}

}  // namespace
}  // namespace dtracer
