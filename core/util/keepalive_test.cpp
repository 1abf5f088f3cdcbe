#include "core/util/keepalive.h"

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include "core/util/asio.h"

namespace dtracer {
namespace {

TEST(Keepalive, TimingsFromOneNumber) {
  const Keepalive k = keepalive_after(10);
  EXPECT_EQ(k.idle, 10);
  EXPECT_EQ(k.interval, 5);
  EXPECT_EQ(k.count, 3);
  EXPECT_EQ(keepalive_after(1).interval, 1);
}

int option(int fd, int level, int name) {
  int value = -1;
  socklen_t size = sizeof value;
  EXPECT_EQ(::getsockopt(fd, level, name, &value, &size), 0);
  return value;
}

TEST(Keepalive, ConfiguredOnATcpSocketReadsBack) {
  namespace asio = boost::asio;
  asio::io_context io;
  asio::ip::tcp::acceptor acceptor(io, {asio::ip::make_address("127.0.0.1"), 0});
  asio::ip::tcp::socket client(io), accepted(io);
  client.connect(acceptor.local_endpoint());
  acceptor.accept(accepted);
  const int fd = accepted.native_handle();
  EXPECT_EQ(option(fd, SOL_SOCKET, SO_KEEPALIVE), 0);
  EXPECT_EQ(configure_keepalive(fd, Keepalive{7, 2, 4}), "");
  EXPECT_EQ(option(fd, SOL_SOCKET, SO_KEEPALIVE), 1);
  EXPECT_EQ(option(fd, IPPROTO_TCP, TCP_KEEPIDLE), 7);
  EXPECT_EQ(option(fd, IPPROTO_TCP, TCP_KEEPINTVL), 2);
  EXPECT_EQ(option(fd, IPPROTO_TCP, TCP_KEEPCNT), 4);
}

TEST(Keepalive, AFailureSaysWhichOption) {
  EXPECT_NE(configure_keepalive(-1, Keepalive{}).find("SO_KEEPALIVE"), std::string::npos);
}

}  // namespace
}  // namespace dtracer
