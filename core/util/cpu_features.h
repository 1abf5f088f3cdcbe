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

// The width of the kernel the including program is built with.
#ifdef DTRACER_KERNEL_LANES
inline constexpr KernelTarget kBuiltKernel =
    DTRACER_KERNEL_LANES == 16 ? KernelTarget::kAvx512 : KernelTarget::kAvx2;
#endif

// The first step of a program built once a kernel width (`program` is the
// eight-lane build's name, `program`_avx512 the sixteen-lane one's), called
// from a constructor of priority 101, before the kernel's files' own static
// initializers can run an instruction the CPU lacks. On a CPU without
// `built`'s target: one line on stderr and exit status 1. The eight-lane build
// then hands over (execv, with `argv`) to `program`_avx512 from beside its
// own executable where the CPU has AVX-512 (faster, the same pixels), unless
// DTRACER_KERNEL=avx2; DTRACER_KERNEL=avx512 insists (exit 1 where it cannot
// run). Returns when this executable is the one to run.
void run_the_widest_kernel(KernelTarget built, std::string_view program, char** argv);

}  // namespace dtracer
