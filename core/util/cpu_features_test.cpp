#include "core/util/cpu_features.h"

#include <gtest/gtest.h>

namespace dtracer {
namespace {

// An Intel Ivy Bridge: AVX and F16C, none of Haswell's additions.
bool ivy_bridge_has(std::string_view feature) {
  return feature == "avx" || feature == "f16c";
}
bool everything(std::string_view) {
  return true;
}

TEST(CpuFeatures, AnOlderCpuIsToldWhatItLacks) {
  const std::vector<std::string> missing =
      missing_kernel_features(KernelTarget::kAvx2, &ivy_bridge_has);
  EXPECT_EQ(missing, (std::vector<std::string>{"avx2", "bmi", "bmi2", "fma", "lzcnt", "movbe"}));
  EXPECT_EQ(kernel_cpu_error(KernelTarget::kAvx2, missing),
            "this CPU lacks avx2, bmi, bmi2, fma, lzcnt, movbe: the render kernel needs an "
            "x86-64-v3 CPU (AVX2, FMA, BMI2: Intel Haswell, AMD Zen or later)");
}

// A Zen 3: x86-64-v3, no AVX-512.
bool zen3_has(std::string_view feature) {
  return !feature.starts_with("avx512");
}

TEST(CpuFeatures, AnAvx2CpuIsToldWhatTheSixteenLaneKernelNeeds) {
  EXPECT_TRUE(missing_kernel_features(KernelTarget::kAvx2, &zen3_has).empty());
  const std::vector<std::string> missing =
      missing_kernel_features(KernelTarget::kAvx512, &zen3_has);
  EXPECT_EQ(missing,
            (std::vector<std::string>{"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}));
  EXPECT_EQ(kernel_cpu_error(KernelTarget::kAvx512, missing),
            "this CPU lacks avx512f, avx512bw, avx512cd, avx512dq, avx512vl: the sixteen-lane "
            "render kernel needs an x86-64-v4 CPU (AVX-512 F, BW, CD, DQ, VL); dtracer_client "
            "runs the eight-lane kernel on any x86-64-v3 CPU");
  // The wider kernel needs the narrower's features too.
  EXPECT_EQ(missing_kernel_features(KernelTarget::kAvx512, &ivy_bridge_has).size(), 11u);
}

TEST(CpuFeatures, AnX8664V3CpuLacksNothing) {
  for (const KernelTarget target : {KernelTarget::kAvx2, KernelTarget::kAvx512}) {
    EXPECT_TRUE(missing_kernel_features(target, &everything).empty());
    EXPECT_EQ(kernel_cpu_error(target, {}), "");
  }
  // The tests run the kernel, so the CPU running them has its target.
  EXPECT_TRUE(missing_kernel_features(KernelTarget::kAvx2).empty());
  EXPECT_EQ(__builtin_cpu_supports("x86-64-v3") != 0,
            missing_kernel_features(KernelTarget::kAvx2).empty());
  EXPECT_EQ(__builtin_cpu_supports("x86-64-v4") != 0,
            missing_kernel_features(KernelTarget::kAvx512).empty());
}

}  // namespace
}  // namespace dtracer
