#include "core/util/cpu_features.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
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

namespace {

// Runs before main, so no iostreams: one write(2).
void print_line(const std::string& text) {
  const std::string line = text + "\n";
  if (::write(STDERR_FILENO, line.data(), line.size()) < 0) {
    // nowhere to report it; the exit status still says it
  }
}

// `name` beside this process's executable.
std::string beside_this_executable(std::string_view name) {
  char self[4096];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return {};
  const std::string path(self, static_cast<size_t>(n));
  return path.substr(0, path.rfind('/') + 1) + std::string(name);
}

}  // namespace

void run_the_widest_kernel(KernelTarget built, std::string_view program, char** argv) {
  const std::string name = std::string(program) + (built == KernelTarget::kAvx512 ? "_avx512" : "");
  const std::string error = kernel_cpu_error(built, missing_kernel_features(built));
  if (!error.empty()) {
    print_line(name + ": " + error);
    ::_exit(1);
  }
  if (built == KernelTarget::kAvx512) return;
  const char* choice = std::getenv("DTRACER_KERNEL");
  const std::string_view wanted = choice != nullptr ? choice : "";
  if (wanted != "" && wanted != "avx2" && wanted != "avx512") {
    print_line(name + ": DTRACER_KERNEL=" + std::string(wanted) +
               ": expected avx2 (eight lanes) or avx512 (sixteen)");
    ::_exit(1);
  }
  if (wanted == "avx2") return;
  const bool has_avx512 = missing_kernel_features(KernelTarget::kAvx512).empty();
  if (wanted == "" && !has_avx512) return;
  const std::string wide = beside_this_executable(std::string(program) + "_avx512");
  ::execv(wide.c_str(), argv);
  if (wanted == "avx512") {
    print_line(name + ": DTRACER_KERNEL=avx512, but " + wide +
               " cannot run: " + std::strerror(errno));
    ::_exit(1);
  }
  // Not installed beside this one: the eight-lane kernel renders the same pixels.
}

}  // namespace dtracer
