// dtracer_kernel_tests_avx512 is built for x86-64-v4: on a CPU without
// AVX-512 it skips (ctest's SKIP_RETURN_CODE) before any initializer of the
// kernel's files can run an instruction the CPU lacks.
#include <unistd.h>

#include <string>

#include "core/util/cpu_features.h"

namespace {

__attribute__((constructor(101))) void skip_without_avx512() {
  const dtracer::KernelTarget target = dtracer::KernelTarget::kAvx512;
  const std::string error =
      dtracer::kernel_cpu_error(target, dtracer::missing_kernel_features(target));
  if (error.empty()) return;
  const std::string line = "dtracer_kernel_tests_avx512: skipped: " + error + "\n";
  if (::write(STDERR_FILENO, line.data(), line.size()) < 0) {
    // the exit status says it
  }
  ::_exit(77);
}

}  // namespace
