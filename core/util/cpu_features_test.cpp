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
  const std::vector<std::string> missing = missing_kernel_features(&ivy_bridge_has);
  EXPECT_EQ(missing, (std::vector<std::string>{"avx2", "bmi", "bmi2", "fma", "lzcnt", "movbe"}));
  EXPECT_EQ(kernel_cpu_error(missing),
            "this CPU lacks avx2, bmi, bmi2, fma, lzcnt, movbe: the render kernel needs an "
            "x86-64-v3 CPU (AVX2, FMA, BMI2: Intel Haswell, AMD Zen or later)");
}

TEST(CpuFeatures, AnX8664V3CpuLacksNothing) {
  EXPECT_TRUE(missing_kernel_features(&everything).empty());
  EXPECT_EQ(kernel_cpu_error({}), "");
  // The tests run the kernel, so the CPU running them has its target.
  EXPECT_TRUE(missing_kernel_features().empty());
  EXPECT_EQ(__builtin_cpu_supports("x86-64-v3") != 0, missing_kernel_features().empty());
}

}  // namespace
}  // namespace dtracer
