// A client as a farm node that runs as a service: --retry waits for the
// server and comes back after a drop, QUIT ends it with 0, and SIGTERM ends
// the session cleanly (the server sees a plain disconnect).
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <filesystem>
#include <future>
#include <sstream>
#include <thread>

#include "client/net/render_client.h"
#include "core/protocol/protocol.h"
#include "core/protocol/scene_codec.h"
#include "core/util/asio.h"
#include "server/farm/render_server.h"
#include "tests/support/test_render.h"

extern char** environ;

namespace dtracer {
namespace {

using namespace std::chrono_literals;
namespace asio = boost::asio;
using asio::ip::tcp;

// A port where nothing listens (bound once, closed again).
uint16_t free_port() {
  asio::io_context io;
  tcp::acceptor probe(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
  return probe.local_endpoint().port();
}

// run_client with --retry on a thread; its result within a bound, or the
// client is told to stop (so a failing test cannot hang) and -1 comes back.
class RetryingClient {
 public:
  explicit RetryingClient(uint16_t port, ClientOptions options = {}) : options_(options) {
    options_.port = port;
    options_.retry = true;
    options_.retry_seed = 1;
    options_.stop = &stop_;
    result_ = std::async(std::launch::async, [this] { return run_client(options_, log_); });
  }
  ~RetryingClient() {
    stop_ = true;
    if (result_.valid()) result_.wait();
  }
  int result(std::chrono::seconds bound) {
    if (result_.wait_for(bound) != std::future_status::ready) {
      stop_ = true;
      result_.wait();
      return -1;
    }
    return result_.get();
  }
  std::string log() const { return log_.str(); }  // after result()

 private:
  ClientOptions options_;
  std::atomic<bool> stop_{false};
  std::ostringstream log_;
  std::future<int> result_;
};

// A server on `port` that waits for one client, renders frame `p` with it
// (bit for bit the in-process frame) and goes, saying QUIT. Returns its log.
std::string serve_one_frame(const Scene& scene, const RenderParams& p, uint16_t port) {
  std::ostringstream log;
  ServerOptions options;
  options.port = port;
  options.init = p;
  {
    RenderServer server(scene, options, log);
    EXPECT_TRUE(server.wait_for_ready_clients(1, 60s));
    EXPECT_EQ(server.render_frame(p).rgb(), test::render_locally(scene, p).rgb());
  }
  return log.str();
}

TEST(ClientLifecycle, RetryWaitsForTheServerAndExitsZeroOnQuit) {
  const Scene scene = test::load_repo_scene("whitted");
  const RenderParams p = test::small_frame(scene, 2);
  const uint16_t port = free_port();
  RetryingClient client(port);
  std::this_thread::sleep_for(300ms);  // refused at least once
  serve_one_frame(scene, p, port);     // then QUIT
  EXPECT_EQ(client.result(60s), 0) << client.log();
  EXPECT_NE(client.log().find("retrying in"), std::string::npos) << client.log();
}

TEST(ClientLifecycle, RetryReconnectsAfterADropToANewServer) {
  const Scene scene = test::load_repo_scene("whitted");
  const RenderParams p = test::small_frame(scene, 2);
  const uint16_t port = free_port();
  // First a server that takes the HELLO and closes without QUIT (it crashed).
  asio::io_context io;
  std::optional<tcp::acceptor> acceptor;
  acceptor.emplace(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  RetryingClient client(port);
  {
    tcp::socket socket(io);
    acceptor->accept(socket);
    asio::streambuf hello;
    asio::read_until(socket, hello, '\n');
    asio::write(socket, asio::buffer(protocol::format(protocol::make_ok())));
  }  // closed, no QUIT
  acceptor.reset();
  serve_one_frame(scene, p, port);
  EXPECT_EQ(client.result(60s), 0) << client.log();
  EXPECT_NE(client.log().find("the server closed the connection"), std::string::npos)
      << client.log();
}

// A server that ships the whole scene, then its host goes (closed without
// QUIT); the same scene on a restarted server is known to the reconnecting
// client by its id: nothing but SCENE, HAVE and INIT travel.
TEST(ClientLifecycle, ARestartedServerWithTheSameSceneShipsOnlyItsId) {
  const Scene scene = test::load_repo_scene("whitted");
  const RenderParams p = test::small_frame(scene, 2);
  const uint16_t port = free_port();
  RetryingClient client(port);
  {
    asio::io_context io;
    tcp::acceptor acceptor(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    tcp::socket socket(io);
    acceptor.accept(socket);
    protocol::MessageParser parser;
    std::array<char, 4096> buffer;
    auto read = [&] {
      while (true) {
        if (std::optional<protocol::Message> m = parser.next()) return *m;
        parser.feed(std::string_view(buffer.data(), socket.read_some(asio::buffer(buffer))));
      }
    };
    auto send = [&](const protocol::Message& m) {
      asio::write(socket, asio::buffer(protocol::format(m)));
    };
    EXPECT_EQ(read().code, protocol::Code::kHello);
    send(protocol::make_ok());
    const EncodedScene encoded = encode_scene(scene);
    send(protocol::make_scene(encoded.id));
    EXPECT_EQ(read(), protocol::make_ok()) << "a client without the scene asks for it";
    for (const protocol::Message& m : encoded.messages) {
      send(m);
      EXPECT_EQ(read(), protocol::make_ok());
    }
    send(protocol::make_init(p));
    EXPECT_EQ(read(), protocol::make_ok());
  }  // gone without QUIT
  const std::string log = serve_one_frame(scene, p, port);
  EXPECT_EQ(client.result(60s), 0) << client.log();
  EXPECT_NE(log.find("has the scene (it had it: nothing shipped)"), std::string::npos) << log;
}

// With --scene-cache a client that restarts (nothing in memory) finds the
// scene in the directory.
TEST(ClientLifecycle, ASceneCacheDirectoryServesARestartedClient) {
  const Scene scene = test::load_repo_scene("whitted");
  const RenderParams p = test::small_frame(scene, 2);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("dtracer_cache_test_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  ClientOptions options;
  options.scene_cache = dir.string();
  for (const char* expected : {" bytes sent)", "(it had it: nothing shipped)"}) {
    const uint16_t port = free_port();
    RetryingClient client(port, options);  // a new process each time: nothing in memory
    const std::string log = serve_one_frame(scene, p, port);
    EXPECT_EQ(client.result(60s), 0) << client.log();
    EXPECT_NE(log.find(expected), std::string::npos) << log << client.log();
  }
  std::filesystem::remove_all(dir);
}

// The dtracer_client process, started with `args` after HOST PORT.
pid_t start_client_process(uint16_t port, std::vector<std::string> extra) {
  std::vector<std::string> args = {DTRACER_CLIENT_EXE, "127.0.0.1", std::to_string(port)};
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ), 0);
  return pid;
}

// Its wait status within `bound`; killed (and -1) if it does not exit.
int wait_bounded(pid_t pid, std::chrono::seconds bound) {
  const auto deadline = std::chrono::steady_clock::now() + bound;
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(10ms);
  }
  return status;
}

void sigterm_mid_frame_ends_cleanly(const std::vector<std::string>& extra) {
  const Scene scene = test::load_repo_scene("whitted");
  const RenderParams init = test::small_frame(scene, 1);
  RenderParams slow = test::small_frame(scene, 4096);  // many seconds: SIGTERM lands mid-frame
  std::ostringstream log;
  ServerOptions options;
  options.init = init;
  RenderServer server(scene, options, log);
  const pid_t pid = start_client_process(server.port(), extra);
  ASSERT_TRUE(server.wait_for_ready_clients(1, 60s));
  std::promise<void> first_block;
  std::atomic<bool> once{false};
  server.begin_frame(slow, [&](const Block&, const FrameImage&) {
    if (!once.exchange(true)) first_block.set_value();
  });
  ASSERT_EQ(first_block.get_future().wait_for(60s), std::future_status::ready);
  kill(pid, SIGTERM);
  const int status = wait_bounded(pid, 30s);
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status << "\n" << log.str();
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // The server saw a clean disconnect: no bad input, no error report, and
  // (with --retry too) nobody came back.
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (log.str().find("disconnected") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(10ms);
  }
  std::this_thread::sleep_for(1s);  // a retrying client would be back by now
  EXPECT_NE(log.str().find("disconnected"), std::string::npos) << log.str();
  EXPECT_EQ(log.str().find("reported"), std::string::npos) << log.str();
  EXPECT_EQ(log.str().find("BAD"), std::string::npos) << log.str();
  EXPECT_TRUE(server.clients().empty());
}

TEST(ClientLifecycle, SigtermMidFrameEndsTheSessionCleanly) {
  sigterm_mid_frame_ends_cleanly({});
}

TEST(ClientLifecycle, SigtermWithRetryDoesNotReconnect) {
  sigterm_mid_frame_ends_cleanly({"--retry"});
}

}  // namespace
}  // namespace dtracer
