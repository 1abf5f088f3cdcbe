// The render kernel is built for x86-64-v3 (eight lanes) and x86-64-v4
// (sixteen; CMakeLists.txt), so on a CPU without its target its first vector
// instruction kills the process (SIGILL, "Illegal instruction"). The
// programs that run it check the CPU first and say what it lacks, and
// dtracer_client picks the wider kernel where the CPU has it. Built without
// the kernel's flags, so it runs anywhere.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace dtracer {

enum class KernelTarget {
  kAvx2,    // x86-64-v3: AVX2, FMA, BMI2; eight lanes
  kAvx512,  // x86-64-v4: x86-64-v3 and AVX-512 F, BW, CD, DQ, VL; sixteen lanes
};

// The target's features that `has` says are absent, named as GCC's
// __builtin_cpu_supports names them, in a fixed order.
std::vector<std::string> missing_kernel_features(KernelTarget target,
                                                 bool (*has)(std::string_view feature));
// This CPU's.
std::vector<std::string> missing_kernel_features(KernelTarget target);

// "" when nothing is missing, else the one-line error to print.
std::string kernel_cpu_error(KernelTarget target, const std::vector<std::string>& missing);

}  // namespace dtracer
