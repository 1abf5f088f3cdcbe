// The real programs on a LAN of network namespaces: the server in one, each
// client node in its own, joined by veth links that tbf caps or that go down
// like a pulled cable. Each frame must equal the in-process render bit for
// bit. Skipped where namespaces cannot be made (not root, no iproute2, EPERM).
// Timeouts are short (flags) so that each case takes seconds; the waits are
// hang guards, never assertions on speed.
#include "tests/lan/lan.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "core/image/image_io.h"
#include "server/app/server_cli.h"
#include "tests/support/test_render.h"

namespace dtracer {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using test::Lan;
using test::NetnsProcess;

const std::string kScene = std::string(DTRACER_SOURCE_DIR) + "/scenes/whitted/whitted.3ds";
const std::string kConfig = std::string(DTRACER_SOURCE_DIR) + "/scenes/whitted/whitted.cfg";
const std::string kPort = "7000";  // every server has a namespace of its own
const std::string kToken = "lan-test";
constexpr auto kBound = 90s;  // hang guard for any one process

// A frame as the server's command line words (besides scene, I/O and farm).
using FrameWords = std::vector<std::string>;
// Long enough for a link to go down while it renders and for the server to
// notice (--client-timeout 2 s): 384 spp took 1.1 s with three clients on
// the CI host, and backups let the others finish before any drop. Blocks are
// small so that a healthy client answers well within the timeout under load.
const FrameWords kLongFrame = {"--size", "96x64", "--block", "8x8",   "--algorithm",
                               "pt",     "--psm", "off",     "--spp", "3072"};
// The default sampling (adaptive), path traced.
const FrameWords kAdaptiveFrame = {"--size",      "96x64", "--block", "16x16",
                                   "--algorithm", "pt",    "--spp",   "16"};

// The parameters dtracer_server renders for `frame` (its own parser, its
// own camera), for the in-process reference.
RenderParams params_of(const Scene& scene, FrameWords frame) {
  std::vector<std::string> words = {"dtracer_server", kScene, kConfig, "--headless", "-o", "x.exr"};
  words.insert(words.end(), frame.begin(), frame.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  int exit_code = 0;
  const std::optional<ServerCommand> command =
      parse_server_command(static_cast<int>(argv.size()), argv.data(), exit_code);
  if (!command) throw std::runtime_error("bad frame words");
  RenderParams p = command->params;
  p.camera = initial_camera(scene, p.width, p.height);
  return p;
}

// Seconds since midnight of a log line's UTC time stamp
// ("2026-01-02T10:20:30.456Z ... `text`"), of the first line holding `text`.
std::optional<double> stamp_of(const std::string& log, const std::string& text) {
  static const std::regex stamp(R"(T(\d\d):(\d\d):(\d\d\.\d+)Z [^\n]*)");
  for (std::sregex_iterator m(log.begin(), log.end(), stamp), end; m != end; ++m) {
    if (m->str().find(text) == std::string::npos) continue;
    return std::stoi((*m)[1]) * 3600.0 + std::stoi((*m)[2]) * 60.0 + std::stod((*m)[3]);
  }
  return std::nullopt;
}

// The first line of `log` that holds `text`, or "".
std::string line_with(const std::string& log, const std::string& text) {
  const size_t at = log.find(text);
  if (at == std::string::npos) return "";
  const size_t begin = log.rfind('\n', at) == std::string::npos ? 0 : log.rfind('\n', at) + 1;
  return log.substr(begin, log.find('\n', at) - begin);
}

std::string describe(int status) {
  if (status == -1) return "still running after the hang guard (killed)";
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "signal " + std::to_string(WTERMSIG(status));
  return "status " + std::to_string(status);
}

class LanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string why = Lan::unavailable();
    if (!why.empty()) GTEST_SKIP() << "no LAN of network namespaces here: " << why;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("dtracer_lan_" + std::to_string(getpid()) + "_" + info->name());
    fs::create_directories(dir_);
    scene_ = test::load_repo_scene("whitted");
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }

  // dtracer_server in the server's namespace, headless, waiting for `clients`.
  std::unique_ptr<NetnsProcess> start_server(const Lan& lan, const FrameWords& frame,
                                             size_t clients, const std::string& client_timeout,
                                             const std::string& name = "server") {
    std::vector<std::string> argv = {DTRACER_SERVER_EXE,
                                     kScene,
                                     kConfig,
                                     "--headless",
                                     "--listen",
                                     "0.0.0.0",
                                     "--port",
                                     kPort,
                                     "--token",
                                     kToken,
                                     "--clients",
                                     std::to_string(clients),
                                     "--client-timeout",
                                     client_timeout,
                                     "--keepalive",
                                     "2",
                                     "-o",
                                     (dir_ / (name + ".exr")).string()};
    argv.insert(argv.end(), frame.begin(), frame.end());
    auto server =
        std::make_unique<NetnsProcess>(lan.server_namespace(), argv, dir_ / (name + ".log"));
    // Clients started from now on find it listening.
    EXPECT_TRUE(server->wait_for_log("listening on", 1, kBound)) << server->log();
    return server;
  }

  // dtracer_client on `node`, connecting across its link.
  std::unique_ptr<NetnsProcess> start_client(const Lan& lan, size_t node,
                                             std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {
        DTRACER_CLIENT_EXE, lan.server_address(node), kPort, "--token", kToken, "--keepalive", "2"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<NetnsProcess>(lan.node_namespace(node), argv,
                                          dir_ / ("client" + std::to_string(node) + ".log"));
  }

  // The server exits 0 and its image is the in-process render of `frame`.
  void expect_served(NetnsProcess& server, const FrameWords& frame,
                     const std::string& name = "server") {
    const int status = server.wait(kBound);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << "server: " << describe(status) << "\n"
        << server.log();
    const FrameImage served = read_linear_image(dir_ / (name + ".exr"));
    const FrameImage local = test::render_locally(scene_, params_of(scene_, frame));
    EXPECT_EQ(served.rgb(), local.rgb()) << server.log();
    EXPECT_EQ(served.samples(), local.samples());
  }

  fs::path dir_;
  Scene scene_;
};

// A node's cable is pulled while it renders: the server hears nothing for
// --client-timeout, drops it, and the other two finish the frame.
TEST_F(LanTest, LinkDownMidFrameTheOthersFinishIt) {
  Lan lan(3);
  auto server = start_server(lan, kLongFrame, 3, "2");
  std::vector<std::unique_ptr<NetnsProcess>> clients;
  for (size_t node = 0; node < 3; ++node) clients.push_back(start_client(lan, node));
  ASSERT_TRUE(server->wait_for_log("has the scene", 3, kBound)) << server->log();
  std::this_thread::sleep_for(300ms);  // the frame is under way (seconds of work)
  lan.set_link(0, false);
  expect_served(*server, kLongFrame);
  const std::string drop = line_with(server->log(), "silent for");
  EXPECT_NE(drop.find(lan.node_address(0) + ":"), std::string::npos) << server->log();
  EXPECT_NE(drop.find("while it owed BLOCKs"), std::string::npos)
      << "the node was not dropped mid-frame:\n"
      << server->log();
  for (size_t node = 1; node < 3; ++node)
    EXPECT_EQ(describe(clients[node]->wait(kBound)), "exit 0");
}

// The scene (167 KB packed) crosses a 512 kbit/s link in several times
// --client-timeout: the node is kept while it takes the bytes, joins and
// renders the frame alone. The timeout leaves the client time to decode the
// last message and answer it when the suite's other tests hold both cores (at
// 0.5 s a CI run once dropped it there, after every byte had been taken).
TEST_F(LanTest, SlowLinkNodeJoinsAndRenders) {
  constexpr double kTimeout = 0.8;  // seconds; the scene takes about 2.6 s to cross
  Lan lan(1);
  lan.cap(0, "512kbit");
  const FrameWords frame = {"--size", "96x64", "--block", "16x16"};  // Whitted, adaptive
  auto server = start_server(lan, frame, 1, std::to_string(kTimeout));
  auto client = start_client(lan, 0);
  expect_served(*server, frame);
  const std::string log = server->log();
  EXPECT_EQ(log.find("silent for"), std::string::npos) << log;
  const auto connected = stamp_of(log, ": connected"), ready = stamp_of(log, ": has the scene");
  ASSERT_TRUE(connected && ready) << log;
  EXPECT_GT(*ready - *connected, 2 * kTimeout) << "the link was not slow enough to test anything:\n"
                                               << log;
  EXPECT_EQ(describe(client->wait(kBound)), "exit 0") << client->log();
}

// The server is killed mid-frame (no QUIT) and started again: --retry
// clients reconnect, render the new server's frame, and exit 0 on its QUIT.
TEST_F(LanTest, RetryingClientsSurviveAServerRestart) {
  Lan lan(2);
  auto first = start_server(lan, kLongFrame, 2, "2", "first");
  std::vector<std::unique_ptr<NetnsProcess>> clients;
  for (size_t node = 0; node < 2; ++node) clients.push_back(start_client(lan, node, {"--retry"}));
  ASSERT_TRUE(first->wait_for_log("has the scene", 2, kBound)) << first->log();
  std::this_thread::sleep_for(300ms);
  first->signal(SIGKILL);
  EXPECT_EQ(describe(first->wait(kBound)), "signal 9");
  auto second = start_server(lan, kAdaptiveFrame, 2, "2", "second");
  expect_served(*second, kAdaptiveFrame, "second");
  for (auto& client : clients) {
    EXPECT_EQ(describe(client->wait(kBound)), "exit 0") << client->log();
    EXPECT_NE(client->log().find("retrying in"), std::string::npos) << client->log();
  }
}

// One node on 1 Mbit/s among fast ones, default (adaptive) sampling: the
// frame completes with every node, bit for bit. How long it takes is
// bench/farm/straggler.sh's business.
TEST_F(LanTest, StragglerOnASlowLinkFrameCompletes) {
  Lan lan(3);
  lan.cap(2, "1mbit");
  auto server = start_server(lan, kAdaptiveFrame, 3, "2");
  std::vector<std::unique_ptr<NetnsProcess>> clients;
  for (size_t node = 0; node < 3; ++node) clients.push_back(start_client(lan, node));
  expect_served(*server, kAdaptiveFrame);
  EXPECT_NE(server->log().find("3 client(s)"), std::string::npos) << server->log();
  for (auto& client : clients) EXPECT_EQ(describe(client->wait(kBound)), "exit 0") << client->log();
}

}  // namespace
}  // namespace dtracer
