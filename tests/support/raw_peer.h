// A raw TCP peer on loopback that a test scripts message by message: it
// speaks the protocol through MessageParser, with no client code behind it.
#pragma once

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/time.h>

#include <array>
#include <optional>
#include <string_view>

#include "core/protocol/protocol.h"
#include "core/util/asio.h"

namespace dtracer::test {

class RawPeer {
 public:
  explicit RawPeer(uint16_t port) : socket_(io_) {
    namespace asio = boost::asio;
    socket_.connect(asio::ip::tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    // A hang guard: a read that waits this long gives up as if closed.
    const timeval limit{60, 0};
    ::setsockopt(socket_.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &limit, sizeof limit);
  }
  void send(std::string_view bytes) { boost::asio::write(socket_, boost::asio::buffer(bytes)); }
  void send(const protocol::Message& m) { send(protocol::format(m)); }
  // The next message, or nullopt once the server has closed the connection.
  std::optional<protocol::Message> read() {
    while (true) {
      if (auto m = parser_.next()) return m;
      boost::system::error_code error;
      const size_t n = socket_.read_some(boost::asio::buffer(buffer_), error);
      if (error) return std::nullopt;
      parser_.feed(std::string_view(buffer_.data(), n));
    }
  }
  // Says HELLO and acknowledges the scene up to INIT, like a real client.
  void handshake() {
    send(protocol::make_hello());
    ASSERT_EQ(read()->code, protocol::Code::kOk);
    while (true) {
      const auto m = read();
      ASSERT_TRUE(m.has_value());
      send(protocol::make_ok());
      if (m->code == protocol::Code::kInit) return;
    }
  }

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket socket_;
  protocol::MessageParser parser_;
  std::array<char, 65536> buffer_;
};

}  // namespace dtracer::test
