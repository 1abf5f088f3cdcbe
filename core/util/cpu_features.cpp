#include "core/util/cpu_features.h"

#include <span>

namespace dtracer {
namespace {

// x86-64-v3 beyond x86-64-v2 (which every x86-64-v3 CPU has too).
constexpr std::string_view kAvx2Features[] = {"avx",  "avx2", "bmi",   "bmi2",
                                              "f16c", "fma",  "lzcnt", "movbe"};
// x86-64-v4 beyond x86-64-v3.
constexpr std::string_view kAvx512Features[] = {"avx512f", "avx512bw", "avx512cd", "avx512dq",
                                                "avx512vl"};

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
  if (feature == "avx512f") return __builtin_cpu_supports("avx512f");
  if (feature == "avx512bw") return __builtin_cpu_supports("avx512bw");
  if (feature == "avx512cd") return __builtin_cpu_supports("avx512cd");
  if (feature == "avx512dq") return __builtin_cpu_supports("avx512dq");
  if (feature == "avx512vl") return __builtin_cpu_supports("avx512vl");
  return false;
}

void add_missing(std::span<const std::string_view> features, bool (*has)(std::string_view),
                 std::vector<std::string>& missing) {
  for (const std::string_view feature : features) {
    if (!has(feature)) missing.emplace_back(feature);
  }
}

}  // namespace

std::vector<std::string> missing_kernel_features(KernelTarget target,
                                                 bool (*has)(std::string_view feature)) {
  std::vector<std::string> missing;
  add_missing(kAvx2Features, has, missing);
  if (target == KernelTarget::kAvx512) add_missing(kAvx512Features, has, missing);
  return missing;
}

std::vector<std::string> missing_kernel_features(KernelTarget target) {
  __builtin_cpu_init();  // may run before any constructor (see client/main.cpp)
  return missing_kernel_features(target, &this_cpu_has);
}

std::string kernel_cpu_error(KernelTarget target, const std::vector<std::string>& missing) {
  if (missing.empty()) return {};
  std::string names;
  for (const std::string& feature : missing) names += (names.empty() ? "" : ", ") + feature;
  if (target == KernelTarget::kAvx512) {
    return "this CPU lacks " + names +
           ": the sixteen-lane render kernel needs an x86-64-v4 CPU (AVX-512 F, BW, CD, DQ, "
           "VL); dtracer_client runs the eight-lane kernel on any x86-64-v3 CPU";
  }
  return "this CPU lacks " + names +
         ": the render kernel needs an x86-64-v3 CPU (AVX2, FMA, BMI2: Intel Haswell, AMD "
         "Zen or later)";
}

}  // namespace dtracer
