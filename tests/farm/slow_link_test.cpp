// Clients behind slow links on loopback: a small receive buffer and a reader
// that takes the scene a little at a time, against a server whose
// --client-timeout is a fraction of the time the scene takes to ship. The
// silence clock must not run while the peer is still taking our bytes, and
// must still run when it stops taking them. Plain POSIX sockets with poll()
// deadlines, so no case can hang.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <sstream>
#include <string>
#include <thread>

#include "core/protocol/protocol.h"
#include "server/farm/render_server.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

using namespace std::chrono_literals;
using protocol::Code;
using Clock = std::chrono::steady_clock;

constexpr double kTimeout = 0.5;  // seconds: the scene takes several times this to read
constexpr int kReceiveBuffer = 16 << 10;
constexpr size_t kReadSize = 32 << 10;
constexpr auto kReadPause = 20ms;  // about 1.6 MB/s

// About 4 MB of geometry: more than the peer's buffers hold, and more than
// kTimeout of reading at the pace above. The corners are jittered with
// hashed offsets so that packing (zstd) cannot shrink the scene much.
Scene large_scene() {
  Scene s;
  const uint32_t material = test::add_material(s, test::diffuse_material({0.8f, 0.8f, 0.8f}));
  uint32_t state = 12345;
  const auto jitter = [&state] {
    state = state * 1664525u + 1013904223u;
    return static_cast<float>(state >> 8) * 0x1p-25f;  // [0, 0.5)
  };
  for (int i = 0; i < 64000; ++i) {
    const float x = static_cast<float>(i % 256), y = static_cast<float>(i / 256);
    test::add_triangle(s, {x + jitter(), y + jitter(), jitter()},
                       {x + 1 + jitter(), y + jitter(), jitter()},
                       {x + jitter(), y + 1 + jitter(), jitter()}, material);
  }
  s.lights = {PointLight{"lamp", {0, 0, 10}, {5, 5, 5}}};
  return s;
}

RenderParams small_frame() {
  RenderParams p;
  p.width = p.height = 8;
  p.block_width = p.block_height = 4;
  p.camera = CameraView{{128, -50, 50}, {128, 128, 0}, {0, 0, 1}, 45};
  return p;
}

// A client socket whose receive buffer is set before connect (so the
// window it announces stays small).
int connect_slow(uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &kReceiveBuffer, sizeof kReceiveBuffer);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(port);
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  return fd;
}

bool send_all(int fd, const std::string& bytes) {
  return ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size());
}

// What a slow reader got from the server.
struct SlowRead {
  size_t bytes = 0;
  size_t scene_messages = 0;
  bool init = false;    // INIT arrived and was acknowledged
  bool closed = false;  // the server closed on us
};

// Says HELLO, then reads kReadSize every kReadPause, answering each scene
// message and INIT with OK like a client, until INIT or `deadline`.
SlowRead read_slowly(int fd, Clock::time_point deadline) {
  SlowRead out;
  protocol::MessageParser parser;
  parser.set_max_payload(1u << 30);
  send_all(fd, protocol::format(protocol::make_hello()));
  std::string buffer(kReadSize, '\0');
  while (!out.init && Clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = ::recv(fd, buffer.data(), buffer.size(), 0);
    if (n <= 0) {
      out.closed = true;
      break;
    }
    out.bytes += static_cast<size_t>(n);
    parser.feed(std::string_view(buffer.data(), static_cast<size_t>(n)));
    while (std::optional<protocol::Message> m = parser.next()) {
      if (protocol::is_error(m->code) || m->code == Code::kQuit) {
        out.closed = true;
        return out;
      }
      if (m->code == Code::kOk) continue;
      if (m->code == Code::kInit) out.init = true;
      if (protocol::has_payload(m->code)) ++out.scene_messages;
      send_all(fd, protocol::format(protocol::make_ok()));
    }
    std::this_thread::sleep_for(kReadPause);
  }
  return out;
}

// Waits (bounded) until the server has `count` connections.
bool wait_for_clients(const RenderServer& server, size_t count, Clock::duration timeout) {
  const auto deadline = Clock::now() + timeout;
  while (server.clients().size() != count) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

TEST(SlowLink, HealthySlowReaderGetsTheWholeSceneAndIsKept) {
  std::ostringstream log;
  ServerOptions options;
  options.init = small_frame();
  options.client_timeout = kTimeout;
  RenderServer server(large_scene(), options, log);
  const int fd = connect_slow(server.port());
  const auto start = Clock::now();
  const SlowRead read = read_slowly(fd, start + 60s);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  EXPECT_FALSE(read.closed) << "dropped after " << read.bytes << " bytes, " << seconds << " s";
  EXPECT_TRUE(read.init) << read.bytes << " bytes in " << seconds << " s";
  EXPECT_GE(read.scene_messages, 4u);
  EXPECT_GT(seconds, 3 * kTimeout) << "the link was not slow enough to test anything";
  EXPECT_TRUE(server.wait_for_ready_clients(1, 5s));
  // Idle now (it owes nothing): it stays.
  std::this_thread::sleep_for(std::chrono::duration<double>(2 * kTimeout));
  EXPECT_EQ(server.clients().size(), 1u);
  ::close(fd);
  EXPECT_EQ(log.str().find("silent for"), std::string::npos) << log.str();
}

TEST(SlowLink, PeerThatStopsReadingIsStillDropped) {
  std::ostringstream log;
  ServerOptions options;
  options.init = small_frame();
  options.client_timeout = kTimeout;
  RenderServer server(large_scene(), options, log);
  const int fd = connect_slow(server.port());
  // HELLO and the answer to SCENE (send the scene), then it reads no more.
  ASSERT_TRUE(send_all(
      fd, protocol::format(protocol::make_hello()) + protocol::format(protocol::make_ok())));
  ASSERT_TRUE(wait_for_clients(server, 1, 5s));
  EXPECT_TRUE(wait_for_clients(server, 0, 10s)) << "the deaf peer was kept";
  ::close(fd);
  const std::string text = log.str();
  EXPECT_NE(text.find("silent for"), std::string::npos) << text;
  EXPECT_NE(text.find("the scene"), std::string::npos) << "the drop says what it owed:\n" << text;
}

// The server runs in this process, so the socket it accepted for us is one
// of our descriptors: the one whose peer is our client socket.
int accepted_socket_of(int client) {
  sockaddr_in local{};
  socklen_t size = sizeof local;
  ::getsockname(client, reinterpret_cast<sockaddr*>(&local), &size);
  for (int fd = 0; fd < 4096; ++fd) {
    sockaddr_in peer{};
    size = sizeof peer;
    if (fd == client || ::getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &size) != 0) continue;
    if (peer.sin_family == AF_INET && peer.sin_port == local.sin_port) return fd;
  }
  return -1;
}

int option(int fd, int level, int name) {
  int value = -1;
  socklen_t size = sizeof value;
  ::getsockopt(fd, level, name, &value, &size);
  return value;
}

// --keepalive: every accepted connection probes an idle peer, so a client
// whose host vanished is noticed although it owes nothing.
TEST(SlowLink, AcceptedConnectionsHaveTcpKeepalive) {
  std::ostringstream log;
  ServerOptions options;
  options.init = small_frame();
  options.keepalive = 7;
  RenderServer server(large_scene(), options, log);
  const int fd = connect_slow(server.port());
  ASSERT_TRUE(wait_for_clients(server, 1, 5s));
  const int accepted = accepted_socket_of(fd);
  ASSERT_GE(accepted, 0);
  EXPECT_EQ(option(accepted, SOL_SOCKET, SO_KEEPALIVE), 1);
  EXPECT_EQ(option(accepted, IPPROTO_TCP, TCP_KEEPIDLE), 7);
  EXPECT_EQ(option(accepted, IPPROTO_TCP, TCP_KEEPINTVL), 3);
  EXPECT_EQ(option(accepted, IPPROTO_TCP, TCP_KEEPCNT), 3);
  EXPECT_EQ(option(fd, SOL_SOCKET, SO_KEEPALIVE), 0) << "found our own socket";
  ::close(fd);
}

}  // namespace
}  // namespace dtracer
