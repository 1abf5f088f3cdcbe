#include "core/util/cpu_features.h"

namespace dtracer {
namespace {

// x86-64-v3 beyond x86-64-v2 (which every x86-64-v3 CPU has too).
constexpr std::string_view kKernelFeatures[] = {"avx",  "avx2", "bmi",   "bmi2",
                                                "f16c", "fma",  "lzcnt", "movbe"};

// __builtin_cpu_supports takes only a literal, hence one line a name.
bool this_cpu_has(std::string_view feature) {
  if (feature == "avx") return __builtin_cpu_supports("avx");
  if (feature == "avx2") return __builtin_cpu_supports("avx2");
  if (feature == "bmi") return __builtin_cpu_supports("bmi");
  if (feature == "bmi2") return __builtin_cpu_supports("bmi2");
  if (feature == "f16c") return __builtin_cpu_supports("f16c");
  if (feature == "fma") return __builtin_cpu_supports("fma");
  if (feature == "lzcnt") return __builtin_cpu_supports("lzcnt");
  if (feature == "movbe") return __builtin_cpu_supports("movbe");
  return false;
}

}  // namespace

std::vector<std::string> missing_kernel_features(bool (*has)(std::string_view feature)) {
  std::vector<std::string> missing;
  for (const std::string_view feature : kKernelFeatures) {
    if (!has(feature)) missing.emplace_back(feature);
  }
  return missing;
}

std::vector<std::string> missing_kernel_features() {
  __builtin_cpu_init();  // may run before any constructor (see client/main.cpp)
  return missing_kernel_features(&this_cpu_has);
}

std::string kernel_cpu_error(const std::vector<std::string>& missing) {
  if (missing.empty()) return {};
  std::string names;
  for (const std::string& feature : missing) names += (names.empty() ? "" : ", ") + feature;
  return "this CPU lacks " + names +
         ": the render kernel needs an x86-64-v3 CPU (AVX2, FMA, BMI2: Intel Haswell, AMD "
         "Zen or later)";
}

}  // namespace dtracer
