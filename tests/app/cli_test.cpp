// The command line is a contract: these run the real binaries.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/image/image_io.h"
#include "core/util/asio.h"
#include "server/app/server_cli.h"
#include "tests/support/command.h"
#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int exit_code;
  std::string output;  // stdout and stderr
};

Outcome run(const std::string& arguments) {
  const auto [status, output] =
      test::run_command(std::string(DTRACER_SERVER_EXE) + " " + arguments + " 2>&1");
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

// The frame's log line reports the estimated RMSE, and the EXR holds each
// pixel's estimated variance of the mean beside its count.
TEST(Cli, TheLogReportsTheEstimateAndTheExrHoldsTheVariance) {
  const fs::path dir = temp_dir();
  const Outcome r = run(kWhitted + " 32 24 --algorithm pt --spp 8 --psm off --headless "
                                   "--local-clients 1 -o " + (dir / "a.exr").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const FrameImage exr = read_linear_image(dir / "a.exr");
  EXPECT_EQ(exr.samples()[0], 8u);
  const auto positive = std::count_if(exr.variance().begin(), exr.variance().end(),
                                      [](float v) { return v > 0.0f; });
  EXPECT_GT(positive, 0);
  std::ostringstream expected;
  expected << "estimated RMSE " << std::setprecision(4) << exr.estimated_rmse() << ",";
  EXPECT_NE(r.output.find(expected.str()), std::string::npos) << expected.str() << "\n" << r.output;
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
      {kWhitted + " --target-error -0.1 --headless -o x.png", "--target-error"},
      // Its clients failed with "std::bad_alloc" and the server waited for others.
      {kWhitted + " --depth 4294967295 --headless -o x.png",
       "--depth: Value 4294967295 not in range"},
      {kWhitted + " --bounces 1025 --headless -o x.png", "--bounces: Value 1025 not in range"},
      {kWhitted + " --block 8192x8192 --headless -o x.png",
       "--block: '8192x8192' exceeds 16777216 pixels"},
      {kWhitted + " --size 40000x30 --headless -o x.png", "--size: a side exceeds 32768"},
      {kWhitted + " --target-error nan --headless -o x.png", "--target-error"},
      {kWhitted + " --psm off --target-error 0.01 --headless -o x.png",
       "--target-error: needs an adaptive --psm"},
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

// A time limit or an error target is the frame's budget: without --spp the
// pixels are not held to one sample, which would spend none of it.
TEST(Cli, ABudgetWithoutSppLetsPixelsTakeWhatItAllows) {
  for (const char* budget : {"--time-limit", "--target-error"}) {
    const std::optional<ServerCommand> open = parse({"scene.3ds", budget, "0.5"});
    ASSERT_TRUE(open) << budget;
    EXPECT_EQ(open->params.spp, kMaxSpp) << budget;
    const std::optional<ServerCommand> capped = parse({"scene.3ds", budget, "0.5", "--spp", "256"});
    ASSERT_TRUE(capped) << budget;
    EXPECT_EQ(capped->params.spp, 256u) << budget;
  }
  const std::optional<ServerCommand> cut_fixed =
      parse({"scene.3ds", "--psm", "off", "--time-limit", "2"});
  ASSERT_TRUE(cut_fixed);
  EXPECT_EQ(cut_fixed->params.spp, kMaxSpp) << "fixed sampling cut by the clock";
  const std::optional<ServerCommand> plain = parse({"scene.3ds"});
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->params.spp, 1u);
}

TEST(Cli, EveryBinaryHasHelp) {
  const Outcome server = run("--help");
  EXPECT_EQ(server.exit_code, 0);
  EXPECT_NE(server.output.find("--local-clients"), std::string::npos);
  const auto [status, output] = test::run_command(std::string(DTRACER_CLIENT_EXE) + " --help 2>&1");
  EXPECT_EQ(status, 0);
  EXPECT_NE(output.find("HOST"), std::string::npos);
}

// A port nobody listens on now (bound and released at once).
uint16_t free_port() {
  boost::asio::io_context io;
  boost::asio::ip::tcp::acceptor acceptor(io, {boost::asio::ip::make_address("127.0.0.1"), 0});
  return acceptor.local_endpoint().port();
}

// The listen check runs before the scene loads (which may take minutes):
// the scene here does not even exist, and the error is the address's.
TEST(Cli, ListenFailureNamesAddressAndPortBeforeTheSceneLoads) {
  boost::asio::io_context io;
  boost::asio::ip::tcp::acceptor taken(io, {boost::asio::ip::make_address("127.0.0.1"), 0});
  const std::string port = std::to_string(taken.local_endpoint().port());
  struct Case {
    std::string listen, expected;
  };
  const std::vector<Case> cases = {
      {"127.0.0.1 --port " + port, "cannot listen on 127.0.0.1:" + port + ": "},
      {"192.0.2.1 --port 4711", "cannot listen on 192.0.2.1:4711: "},  // not ours (TEST-NET-1)
  };
  for (const Case& c : cases) {
    const Outcome r = run(kScenes + "whitted/missing.3ds --headless -o x.png --listen " + c.listen);
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.listen << "\n" << r.output;
    EXPECT_EQ(r.output.find("missing.3ds"), std::string::npos) << r.output;
  }
}

// --listen takes a host name too.
TEST(Cli, ListenResolvesAHostName) {
  EXPECT_NO_THROW(check_listen("localhost", 0));
  EXPECT_NO_THROW(check_listen("127.0.0.1", 0));
}

// Starts a binary with stdout and stderr going to `log`.
pid_t spawn(const std::vector<std::string>& words, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    for (const std::string& w : words) argv.push_back(const_cast<char*>(w.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

std::string contents(const fs::path& file) {
  std::ifstream in(file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

bool wait_for_text(const fs::path& log, const std::string& text, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (contents(log).find(text) == std::string::npos) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

// The exit code; -1 if killed by a signal, -2 if still running after `timeout` (then killed).
int wait_exit(pid_t pid, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// SIGTERM mid-frame: both clients are told QUIT (and exit 0), nothing is
// handed over or written to them after it, and the server exits by itself
// with 128 + SIGTERM (the frame was not finished). Small blocks: a client
// looks for QUIT between blocks.
TEST(Cli, SigtermTellsTheClientsQuitAndExits) {
  const fs::path dir = temp_dir();
  const std::string port = std::to_string(free_port());
  const pid_t server =
      spawn({DTRACER_SERVER_EXE, kScenes + "whitted/whitted.3ds", kScenes + "whitted/whitted.cfg",
             "320", "240", "--block", "8x8", "--spp", "1024", "--psm", "off", "--headless", "-o",
             (dir / "never.png").string(), "--port", port, "--clients", "2"},
            dir / "server.log");
  ASSERT_TRUE(wait_for_text(dir / "server.log", "waiting for", std::chrono::seconds(60)))
      << contents(dir / "server.log");
  std::vector<pid_t> clients;
  for (int i = 0; i < 2; ++i) {
    const fs::path log = dir / ("client" + std::to_string(i) + ".log");
    clients.push_back(spawn({DTRACER_CLIENT_EXE, "127.0.0.1", port}, log));
  }
  EXPECT_TRUE(wait_for_text(dir / "server.log", "has the scene", std::chrono::seconds(60)));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // mid-frame
  ::kill(server, SIGTERM);
  EXPECT_EQ(wait_exit(server, std::chrono::seconds(20)), 128 + SIGTERM)
      << contents(dir / "server.log");
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(wait_exit(clients[i], std::chrono::seconds(20)), 0)
        << contents(dir / ("client" + std::to_string(i) + ".log"));
  }
  const std::string log = contents(dir / "server.log");
  EXPECT_NE(log.find("stopped by SIGTERM"), std::string::npos) << log;
  EXPECT_EQ(log.find("write failed"), std::string::npos) << log;
  EXPECT_EQ(log.find(" of frame 1: from "), std::string::npos) << log;  // no hand-over after QUIT
  EXPECT_FALSE(fs::exists(dir / "never.png"));
  fs::remove_all(dir);
}

// The pid of a process whose parent is `parent` (its first child), or 0.
pid_t child_of(pid_t parent) {
  for (const auto& entry : fs::directory_iterator("/proc")) {
    std::ifstream stat(entry.path() / "stat");
    std::string pid, name, state;
    pid_t ppid = 0;
    // /proc/PID/stat: pid (comm) state ppid ...; dtracer's names hold no spaces.
    if (stat >> pid >> name >> state >> ppid && ppid == parent) return std::stoi(pid);
  }
  return 0;
}

// Its only local client killed mid-frame, a headless server does not wait
// for ever for another: it stops, says how the client ended, exits 1 and
// writes no image.
TEST(Cli, HeadlessServerStopsWhenEveryLocalClientIsGone) {
  const fs::path dir = temp_dir();
  const pid_t server =
      spawn({DTRACER_SERVER_EXE, kScenes + "whitted/whitted.3ds", kScenes + "whitted/whitted.cfg",
             "320", "240", "--block", "8x8", "--spp", "1024", "--psm", "off", "--headless", "-o",
             (dir / "never.png").string(), "--local-clients", "1"},
            dir / "server.log");
  ASSERT_TRUE(wait_for_text(dir / "server.log", "has the scene", std::chrono::seconds(60)))
      << contents(dir / "server.log");
  const pid_t client = child_of(server);
  ASSERT_GT(client, 0);
  ::kill(client, SIGKILL);
  EXPECT_EQ(wait_exit(server, std::chrono::seconds(30)), 1) << contents(dir / "server.log");
  const std::string log = contents(dir / "server.log");
  EXPECT_NE(log.find("every local client exited (local client 1 (pid " + std::to_string(client) +
                     ") was killed by signal 9"),
            std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(dir / "never.png"));
  fs::remove_all(dir);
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
