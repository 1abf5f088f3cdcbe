// The command line is a contract: these run the real binaries.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "core/image/image_io.h"
#include "server/app/server_cli.h"
#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int exit_code;
  std::string output;  // stdout and stderr
};

Outcome run(const std::string& arguments) {
  const std::string command =
      std::string(DTRACER_SERVER_EXE) + " " + arguments + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  std::string output;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) output.append(buffer, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

const std::string kScenes = std::string(DTRACER_SOURCE_DIR) + "/scenes/";
const std::string kWhitted =
    kScenes + "whitted/whitted.3ds " + kScenes + "whitted/whitted.cfg";

fs::path temp_dir() {
  const fs::path dir = fs::temp_directory_path() / ("dtracer_cli_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir;
}

TEST(Cli, HeadlessWithLocalClientsWritesEveryFormat) {
  const fs::path dir = temp_dir();
  const Outcome r = run(kWhitted + " 64 48 --headless --local-clients 2 -o " +
                    (dir / "a.exr").string() + " -o " + (dir / "a.png").string() + " -o " +
                    (dir / "a.bmp").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* name : {"a.exr", "a.png", "a.bmp"}) EXPECT_TRUE(fs::exists(dir / name)) << name;
  const FrameImage exr = read_linear_image(dir / "a.exr");
  EXPECT_EQ(exr.width(), 64u);
  EXPECT_EQ(exr.height(), 48u);
  EXPECT_EQ(exr.samples()[0], 1u);
  fs::remove_all(dir);
}

TEST(Cli, FlagFormsEqualThePositionalForms) {
  const fs::path dir = temp_dir();
  const Outcome a = run(kWhitted + " 40 30 --headless --local-clients 1 -o " + (dir / "a.exr").string());
  const Outcome b = run(kWhitted + " --size 40x30 --block 8x8 --headless --local-clients 3 -o " +
                    (dir / "b.exr").string());
  ASSERT_EQ(a.exit_code, 0) << a.output;
  ASSERT_EQ(b.exit_code, 0) << b.output;
  EXPECT_EQ(read_linear_image(dir / "a.exr").rgb(), read_linear_image(dir / "b.exr").rgb());
  fs::remove_all(dir);
}

TEST(Cli, ErrorsNameTheProblemAndExitNonZero) {
  const fs::path dir = temp_dir();
  const fs::path bad_config = dir / "bad.cfg";
  std::ofstream(bad_config) << "MODIFY MATERIAL\nname=nosuchmaterial\nreflection=1\n";
  struct Case {
    std::string arguments, expected;
  };
  const std::vector<Case> cases = {
      {kScenes + "whitted/missing.3ds --headless -o x.png", "missing.3ds"},
      {kScenes + "whitted/whitted.3ds " + bad_config.string() + " --headless -o x.png",
       "bad.cfg:2"},
      {kWhitted + " --headless -o out.tiff", "out.tiff"},
      {kWhitted + " --headless", "-o"},
      {kWhitted + " --algorithm xx --headless -o x.png", "--algorithm"},
      {kWhitted + " --block 0x8 --headless -o x.png", "--block"},
      {kWhitted + " --stop-range 0 --headless -o x.png", "--stop-range"},
      {kWhitted + " --stop-range -512 --headless -o x.png", "--stop-range"},
      {kWhitted + " --stop-range nan --headless -o x.png", "--stop-range"},
      {kWhitted + " --range inf --headless -o x.png", "--range"},
  };
  for (const Case& c : cases) {
    const Outcome r = run(c.arguments);
    EXPECT_NE(r.exit_code, 0) << c.arguments;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.arguments << "\n" << r.output;
  }
  fs::remove_all(dir);
}

std::optional<ServerCommand> parse(std::vector<std::string> words) {
  std::vector<char*> argv = {const_cast<char*>("dtracer_server")};
  for (std::string& w : words) argv.push_back(w.data());
  int exit_code = 0;
  return parse_server_command(int(argv.size()), argv.data(), exit_code);
}

// The measured best (docs/accuracy.md) is the default; fixed sampling stays a flag away.
TEST(Cli, AdaptiveIntervalIsTheDefaultAndOffStaysAvailable) {
  const std::optional<ServerCommand> plain = parse({"scene.3ds"});
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->params.pilot, PilotMethod::kInterval);
  EXPECT_EQ(plain->params.stop_range, 1024.0f);
  EXPECT_EQ(plain->params.range, 1.0f);
  const std::optional<ServerCommand> fixed =
      parse({"scene.3ds", "--psm", "off", "--stop-range", "2048", "--range", "4"});
  ASSERT_TRUE(fixed);
  EXPECT_EQ(fixed->params.pilot, PilotMethod::kOff);
  EXPECT_EQ(fixed->params.stop_range, 2048.0f);
  EXPECT_EQ(fixed->params.range, 4.0f);
}

TEST(Cli, EveryBinaryHasHelp) {
  const Outcome server = run("--help");
  EXPECT_EQ(server.exit_code, 0);
  EXPECT_NE(server.output.find("--local-clients"), std::string::npos);
  FILE* pipe = popen((std::string(DTRACER_CLIENT_EXE) + " --help 2>&1").c_str(), "r");
  std::string output;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) output.append(buffer, n);
  EXPECT_EQ(pclose(pipe), 0);
  EXPECT_NE(output.find("HOST"), std::string::npos);
}

TEST(Cli, BadModelsFromOtherToolsGetAClearErrorAndNonZeroExit) {
  const std::optional<fs::path> bad = shared_data("real3ds/bad");
  if (!bad) GTEST_SKIP() << "the shared data is absent";
  for (const auto& entry : fs::directory_iterator(*bad)) {
    const Outcome r = run(entry.path().string() + " --headless -o /tmp/never.png");
    EXPECT_NE(r.exit_code, 0) << entry.path();
    EXPECT_NE(r.output.find(entry.path().filename().string()), std::string::npos) << r.output;
  }
}

}  // namespace
}  // namespace dtracer
