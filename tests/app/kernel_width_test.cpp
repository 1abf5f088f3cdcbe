// The kernel's two widths (core/sampling/simd.h): dtracer_client picks the
// sixteen-lane build on a CPU with AVX-512, and both render the same bits.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/image/image_io.h"
#include "core/util/cpu_features.h"
#include "tests/support/command.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

const std::string kScenes = std::string(DTRACER_SOURCE_DIR) + "/scenes/";

bool sixteen_lanes_here() {
  return DTRACER_AVX512_CLIENT_BUILT && missing_kernel_features(KernelTarget::kAvx512).empty();
}

// The client's --help under DTRACER_KERNEL=`kernel` (unset when empty).
test::CommandOutput client_help(const std::string& kernel) {
  const std::string env =
      kernel.empty() ? "env -u DTRACER_KERNEL " : "DTRACER_KERNEL=" + kernel + " ";
  return test::run_command(env + DTRACER_CLIENT_EXE + " --help 2>&1");
}

TEST(KernelWidth, TheClientRunsTheWidestKernelTheCpuHasUnlessToldOtherwise) {
  const test::CommandOutput forced_eight = client_help("avx2");
  EXPECT_EQ(forced_eight.status, 0);
  EXPECT_NE(forced_eight.output.find("Render kernel: eight lanes"), std::string::npos)
      << forced_eight.output;
  const test::CommandOutput chosen = client_help("");
  EXPECT_EQ(chosen.status, 0);
  const char* expected =
      sixteen_lanes_here() ? "Render kernel: sixteen lanes" : "Render kernel: eight lanes";
  EXPECT_NE(chosen.output.find(expected), std::string::npos) << chosen.output;

  const test::CommandOutput bogus = client_help("avx1024");
  EXPECT_EQ(WEXITSTATUS(bogus.status), 1);
  EXPECT_NE(bogus.output.find("DTRACER_KERNEL=avx1024: expected avx2 (eight lanes) or avx512 "
                              "(sixteen)"),
            std::string::npos)
      << bogus.output;
  if (!sixteen_lanes_here()) {
    // Insisting on a kernel this CPU cannot run is an error, not a crash.
    const test::CommandOutput insisted = client_help("avx512");
    EXPECT_EQ(WEXITSTATUS(insisted.status), 1) << insisted.output;
  }
}

// Renders `scene` with local clients of one kernel width; the frame's EXR.
FrameImage render_with(const std::string& kernel, const std::string& arguments,
                       const fs::path& out) {
  const test::CommandOutput r =
      test::run_command("DTRACER_KERNEL=" + kernel + " " + DTRACER_SERVER_EXE + " " + arguments +
                        " --headless --local-clients 2 -o " + out.string() + " 2>&1");
  EXPECT_EQ(r.status, 0) << r.output;
  return read_linear_image(out);
}

TEST(KernelWidth, EightAndSixteenLanesRenderTheSameBits) {
  if (!sixteen_lanes_here()) GTEST_SKIP() << "no AVX-512 here (or not built): one width only";
  const fs::path dir = fs::temp_directory_path() / ("dtracer_width_" + std::to_string(getpid()));
  fs::create_directories(dir);
  // Whitted with mirrors and refraction; the path tracer adaptive (the
  // default interval stop), on one area light and on many (light selection).
  const std::string frames[] = {
      kScenes + "whitted/whitted.3ds " + kScenes + "whitted/whitted.cfg 96 72 --spp 2",
      kScenes + "cornell/cornell.3ds " + kScenes +
          "cornell/cornell.cfg 64 48 --algorithm pt "
          "--spp 32",
      kScenes + "manylights/manylights.3ds " + kScenes +
          "manylights/manylights.cfg 48 36 --algorithm pt --spp 8 --psm off"};
  for (const std::string& frame : frames) {
    const FrameImage eight = render_with("avx2", frame, dir / "eight.exr");
    const FrameImage sixteen = render_with("avx512", frame, dir / "sixteen.exr");
    ASSERT_EQ(eight.rgb().size(), sixteen.rgb().size()) << frame;
    EXPECT_TRUE(eight.rgb() == sixteen.rgb()) << frame;
    EXPECT_TRUE(eight.samples() == sixteen.samples()) << frame;
    EXPECT_TRUE(eight.variance() == sixteen.variance()) << frame;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dtracer
