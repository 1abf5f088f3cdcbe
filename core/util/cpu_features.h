// The render kernel is built for one target, x86-64-v3 (CMakeLists.txt), so
// on an older CPU its first vector instruction kills the process (SIGILL,
// "Illegal instruction"). The programs that run it check the CPU first and
// say what it lacks. Built without the kernel's flags, so it runs anywhere.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace dtracer {

// The x86-64-v3 features that `has` says are absent, named as GCC's
// __builtin_cpu_supports names them, in a fixed order.
std::vector<std::string> missing_kernel_features(bool (*has)(std::string_view feature));
// This CPU's.
std::vector<std::string> missing_kernel_features();

// "" when nothing is missing, else the one-line error to print.
std::string kernel_cpu_error(const std::vector<std::string>& missing);

}  // namespace dtracer
