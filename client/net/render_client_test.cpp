// The client against a scripted fake server: it must leave with one clear
// line and exit code 1 when the server goes away or sends garbage.
#include "client/net/render_client.h"

#include <gtest/gtest.h>

#include <sstream>
#include <thread>

#include "core/protocol/protocol.h"
#include "core/util/asio.h"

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
  EXPECT_EQ(run_against("OK\n200 VERTICES -5\n", log), 1);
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

}  // namespace
}  // namespace dtracer
