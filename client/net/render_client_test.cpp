// The client against a scripted fake server: it must leave with one clear
// line and exit code 1 when the server goes away, goes silent or sends garbage.
#include "client/net/render_client.h"

#include <gtest/gtest.h>
#include <linux/sockios.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <functional>
#include <future>
#include <sstream>
#include <thread>

#include "core/protocol/protocol.h"
#include "core/protocol/scene_codec.h"
#include "core/util/asio.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;

// Accepts one client, reads its HELLO, answers with `reply` bytes, closes.
struct FakeServer {
  asio::io_context io;
  tcp::acceptor acceptor{io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)};
  std::thread thread;

  explicit FakeServer(std::string reply) {
    thread = std::thread([this, reply] {
      tcp::socket socket(io);
      acceptor.accept(socket);
      asio::streambuf hello;
      asio::read_until(socket, hello, '\n');
      asio::write(socket, asio::buffer(reply));
      boost::system::error_code ignored;
      socket.shutdown(tcp::socket::shutdown_send, ignored);
      std::array<char, 4096> sink;
      while (!ignored) socket.read_some(asio::buffer(sink), ignored);  // until the client leaves
    });
  }
  ~FakeServer() { thread.join(); }
  uint16_t port() const { return acceptor.local_endpoint().port(); }
};

int run_against(const std::string& reply, std::string& log_text) {
  FakeServer server(reply);
  ClientOptions options;
  options.port = server.port();
  std::ostringstream log;
  const int code = run_client(options, log);
  log_text = log.str();
  return code;
}

TEST(RenderClient, ServerGoingAwayIsOneClearLine) {
  std::string log;
  EXPECT_EQ(run_against("OK\n", log), 1);
  EXPECT_NE(log.find("the server closed the connection"), std::string::npos) << log;
}

TEST(RenderClient, GarbageFromTheServerIsNamedAndAnswered) {
  std::string log;
  EXPECT_EQ(run_against("OK\n200 VERTICES raw 5 -5\n", log), 1);
  EXPECT_NE(log.find("sent bad input"), std::string::npos) << log;
  EXPECT_NE(log.find("VERTICES"), std::string::npos) << log;
}

TEST(RenderClient, RefusalIsReported) {
  std::string log;
  EXPECT_EQ(run_against("505 AUTH wrong or missing token\n", log), 1);
  EXPECT_NE(log.find("refused us: wrong or missing token"), std::string::npos) << log;
}

TEST(RenderClient, RenderBeforeTheSceneIsRefused) {
  protocol::RenderJob job;
  job.params.camera.position = {0, -3, 0};
  job.params.camera.target = {0, 0, 0};
  std::string log;
  EXPECT_EQ(run_against("OK\n" + protocol::format(protocol::make_render(job)), log), 1);
  EXPECT_NE(log.find("RENDER before the scene's INIT"), std::string::npos) << log;
}

TEST(RenderClient, NoServerAtAllIsOneClearLine) {
  uint16_t port = 0;
  {
    asio::io_context io;
    tcp::acceptor probe(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    port = probe.local_endpoint().port();
  }  // closed again: nothing listens there now
  ClientOptions options;
  options.port = port;
  std::ostringstream log;
  EXPECT_EQ(run_client(options, log), 1);
  EXPECT_NE(log.str().find("127.0.0.1:" + std::to_string(port)), std::string::npos) << log.str();
}

// Accepts one client, reads its HELLO, sends `bytes` and then says nothing
// without closing (a host that vanished), until the client leaves or 20 s pass.
struct SilentServer {
  asio::io_context io;
  tcp::acceptor acceptor{io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)};
  std::thread thread;

  explicit SilentServer(std::string bytes) {
    thread = std::thread([this, bytes] {
      tcp::socket socket(io);
      acceptor.accept(socket);
      asio::streambuf hello;
      asio::read_until(socket, hello, '\n');
      asio::write(socket, asio::buffer(bytes));
      pollfd fd{socket.native_handle(), POLLIN, 0};
      ::poll(&fd, 1, 20000);  // readable: the client closed (or wrote); bounded either way
    });
  }
  ~SilentServer() { thread.join(); }
  uint16_t port() const { return acceptor.local_endpoint().port(); }
};

int run_against_silent(const std::string& bytes, std::string& log_text) {
  SilentServer server(bytes);
  ClientOptions options;
  options.port = server.port();
  options.read_timeout = 0.5;
  std::atomic<bool> stop{false};
  options.stop = &stop;
  auto result = std::async(std::launch::async, [&] {
    std::ostringstream log;
    const int code = run_client(options, log);
    return std::make_pair(code, log.str());
  });
  if (result.wait_for(std::chrono::seconds(15)) != std::future_status::ready) {
    stop = true;  // a client without the timeout would wait for ever
    ADD_FAILURE() << "the client did not give up on a silent server";
  }
  auto [code, log] = result.get();
  log_text = log;
  return code;
}

TEST(RenderClient, SilenceInTheMiddleOfAMessageTimesOutNamingTheWait) {
  std::string log;
  const std::string half = "OK\n200 VERTICES raw 36 36\n" + std::string(10, '\0');
  EXPECT_EQ(run_against_silent(half, log), 1);
  EXPECT_NE(log.find("waiting for the rest of a message"), std::string::npos) << log;
  EXPECT_NE(log.find("0.5 s"), std::string::npos) << log;
}

TEST(RenderClient, NoReplyToHelloTimesOutNamingTheWait) {
  std::string log;
  EXPECT_EQ(run_against_silent("", log), 1);
  EXPECT_NE(log.find("waiting for the reply to HELLO"), std::string::npos) << log;
}

TEST(RenderClient, SilenceBeforeTheSceneTimesOutNamingTheWait) {
  std::string log;
  EXPECT_EQ(run_against_silent("OK\n", log), 1);
  EXPECT_NE(log.find("waiting for the scene"), std::string::npos) << log;
}

// A stop request (SIGTERM in dtracer_client) is honoured while connecting to
// a host that does not answer: a listener whose accept queue is full drops
// the SYN, as a vanished host would.
TEST(RenderClient, StopWhileConnectingLeavesWithZero) {
  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  ASSERT_EQ(::listen(listener, 0), 0);
  socklen_t size = sizeof address;
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&address), &size);
  std::vector<int> fillers;  // fill the accept queue; non-blocking, their connects may hang
  for (int i = 0; i < 2; ++i) {
    fillers.push_back(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0));
    ::connect(fillers.back(), reinterpret_cast<sockaddr*>(&address), sizeof address);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ClientOptions options;
  options.port = ntohs(address.sin_port);
  std::atomic<bool> stop{false};
  options.stop = &stop;
  std::ostringstream log;
  auto result = std::async(std::launch::async, [&] { return run_client(options, log); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop = true;
  const bool left = result.wait_for(std::chrono::seconds(5)) == std::future_status::ready;
  ::close(listener);  // a connect still waiting is refused at its next SYN
  EXPECT_TRUE(left) << "the client did not see the stop while connecting";
  EXPECT_EQ(result.get(), 0) << log.str();
  for (int fd : fillers) ::close(fd);
}

// What a server sends a client for a frame whose blocks (12 MB: a 1024x1024
// Whitted frame of one sample) are far more than the sockets buffer: the
// scene, INIT, RENDER and one ASSIGN of every block.
std::string a_large_frame() {
  Scene scene;
  const uint32_t grey = test::add_material(scene, test::diffuse_material({0.6f, 0.6f, 0.6f}));
  test::add_floor(scene, 0, 0, 3, 0, grey);
  scene.lights.push_back(PointLight{"lamp", {1, -1, 3}, {8, 8, 8}});
  RenderParams p;
  p.width = p.height = 1024;
  p.camera.position = {0, -3, 2};
  p.camera.target = {0, 0, 0};
  p.algorithm = Algorithm::kRayTracing;
  p.spp = 1;
  p.pilot = PilotMethod::kOff;
  const EncodedScene encoded = encode_scene(scene);
  std::string work = "OK\n" + protocol::format(protocol::make_scene(encoded.id));
  for (const protocol::Message& m : encoded.messages) work += protocol::format(m);
  protocol::BlockList all{1, {}};
  for (uint32_t b = 0; b < block_grid(p).block_count(); ++b) all.blocks.push_back(b);
  return work + protocol::format(protocol::make_init(p)) +
         protocol::format(protocol::make_render({1, p})) +
         protocol::format(protocol::make_assign(all));
}

// A server that hands a client a_large_frame() and then, through a small
// receive window, reads nothing until `reading` is set, then everything,
// parsing it, until the client closes (or is said to have left, or 20 s
// pass).
struct StalledServer {
  asio::io_context io;
  tcp::acceptor acceptor{io};
  std::thread thread;
  std::atomic<bool> reading{false}, client_left{false}, blocks_arrived{false};
  // The thread's until it ends:
  protocol::MessageParser parser;
  int blocks = 0;
  bool closed = false;  // the client closed its side

  StalledServer() {
    acceptor.open(tcp::v4());
    acceptor.set_option(asio::socket_base::receive_buffer_size(4096));
    acceptor.bind(tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    acceptor.listen();
    thread = std::thread([this] { serve(); });
  }
  ~StalledServer() {
    client_left = true;
    if (thread.joinable()) thread.join();
  }
  uint16_t port() const { return acceptor.local_endpoint().port(); }

  void serve() {
    tcp::socket socket(io);
    acceptor.accept(socket);
    asio::streambuf hello;
    asio::read_until(socket, hello, '\n');
    asio::write(socket, asio::buffer(a_large_frame()));
    std::array<char, 1 << 16> buffer;
    for (int i = 0; i < 20000 && !client_left; ++i) {
      int queued = 0;  // more than the client's replies to the scene: blocks
      if (ioctl(socket.native_handle(), FIONREAD, &queued) == 0 && queued >= 2048)
        blocks_arrived = true;
      pollfd fd{socket.native_handle(), POLLIN, 0};
      if (!reading || ::poll(&fd, 1, 1) <= 0) {
        if (!reading) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        continue;
      }
      boost::system::error_code error;
      const size_t n = socket.read_some(asio::buffer(buffer), error);
      if (error) {
        closed = error == asio::error::eof;
        return;
      }
      parser.feed(std::string_view(buffer.data(), n));
      while (std::optional<protocol::Message> m = parser.next())
        blocks += m->code == protocol::Code::kBlock;
    }
  }
};

// The socket of this process connected to 127.0.0.1:`port` (the client
// under test runs on a thread of this process); -1 if there is none.
int socket_connected_to(uint16_t port) {
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd")) {
    int fd = -1;
    try {
      fd = std::stoi(entry.path().filename().string());
    } catch (const std::exception&) {
      continue;
    }
    sockaddr_in peer{};
    socklen_t size = sizeof peer;
    if (getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &size) == 0 &&
        peer.sin_family == AF_INET && ntohs(peer.sin_port) == port)
      return fd;
  }
  return -1;
}

// Runs a client against `server` and asks it to stop once the client cannot
// write: blocks fill the server's window and the client's unsent bytes
// (SIOCOUTQ) have stopped growing for 300 ms, so it waits in a write (its
// send buffer at the most Linux allows; the frame is three times more).
// `then` runs right after the stop. Expects the client gone within 5 s with
// exit code 0.
void stop_while_writing(StalledServer& server, const std::function<void()>& then = {}) {
  ClientOptions options;
  options.port = server.port();
  std::atomic<bool> stop{false};
  options.stop = &stop;
  std::ostringstream log;
  auto result = std::async(std::launch::async, [&] { return run_client(options, log); });
  for (int i = 0; i < 1000 && !server.blocks_arrived; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(server.blocks_arrived) << "no blocks came";
  const int client = socket_connected_to(server.port());
  EXPECT_GE(client, 0);
  int unsent = -1, steady_ms = 0;
  for (int i = 0; i < 1000 && steady_ms < 300; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    int now = 0;
    ioctl(client, SIOCOUTQ, &now);
    steady_ms = now == unsent ? steady_ms + 10 : 0;
    unsent = now;
  }
  EXPECT_GE(steady_ms, 300) << "the client's unsent bytes never stopped growing";
  stop = true;
  if (then) then();
  const bool left = result.wait_for(std::chrono::seconds(5)) == std::future_status::ready;
  EXPECT_TRUE(left) << "the client did not see the stop while its write waited";
  EXPECT_EQ(result.get(), 0);
  EXPECT_NE(log.str().find("asked to stop"), std::string::npos) << log.str();
}

// A server that stopped reading (hung, or stopped with SIGSTOP) while the
// client sends its blocks: the client's write cannot finish, and a stop
// request must still end it, as SIGTERM would, rather than leave it blocked
// until the server closes (20 s here; for ever where the server's kernel
// answers the window probes).
TEST(RenderClient, StopWhileTheServerTakesNothingLeavesWithZero) {
  StalledServer server;
  stop_while_writing(server);
}

// A server that takes the client's bytes again 0.3 s after the stop (a slow
// link's window opening), when the client has seen the stop in its write
// (it looks every 100 ms): the write still finishes, so the server gets whole
// messages, blocks among them, and then the close.
TEST(RenderClient, StopDuringAWriteLetsItFinishWhenTheServerReadsAgain) {
  StalledServer server;
  stop_while_writing(server, [&server] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    server.reading = true;
  });
  server.thread.join();  // it reads on to the close
  EXPECT_GT(server.blocks, 0);
  EXPECT_TRUE(server.closed);
  EXPECT_EQ(server.parser.buffered(), 0u) << "a message was cut short";
}

TEST(RenderClient, KeepaliveIsSetAsAsked) {
  asio::io_context io;
  tcp::socket socket(io, tcp::v4());
  set_keepalive(socket.native_handle(), 10);
  auto get = [&](int level, int name) {
    int value = -1;
    socklen_t size = sizeof value;
    EXPECT_EQ(getsockopt(socket.native_handle(), level, name, &value, &size), 0);
    return value;
  };
  EXPECT_EQ(get(SOL_SOCKET, SO_KEEPALIVE), 1);
  EXPECT_EQ(get(IPPROTO_TCP, TCP_KEEPIDLE), 10);
  EXPECT_EQ(get(IPPROTO_TCP, TCP_KEEPINTVL), 5);
  EXPECT_EQ(get(IPPROTO_TCP, TCP_KEEPCNT), 3);
  set_keepalive(socket.native_handle(), 1.5);  // whole seconds, at least 1
  EXPECT_EQ(get(IPPROTO_TCP, TCP_KEEPIDLE), 2);
  EXPECT_EQ(get(IPPROTO_TCP, TCP_KEEPINTVL), 1);
}

TEST(Backoff, DelaysDoubleToTheCapWithALittleJitter) {
  Backoff backoff(7);
  std::vector<double> delays;
  for (int i = 0; i < 8; ++i) delays.push_back(backoff.next().count());
  const double base[] = {0.5, 1, 2, 4, 8, 10, 10, 10};
  for (int i = 0; i < 8; ++i) {
    EXPECT_GE(delays[i], base[i]) << i;
    EXPECT_LE(delays[i], base[i] * 1.1) << i;
  }
  for (int i = 1; i < 5; ++i) EXPECT_GT(delays[i], delays[i - 1]) << i;
  EXPECT_NE(delays[5], delays[6]) << "jittered at the cap too";
}

TEST(Backoff, SameSeedSameDelaysAndResetStartsOver) {
  Backoff a(42), b(42);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(a.next(), b.next());
  a.reset();
  EXPECT_LE(a.next().count(), 0.55);
  EXPECT_GE(a.next().count(), 1.0);
}

}  // namespace
}  // namespace dtracer
