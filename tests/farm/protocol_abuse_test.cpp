// Malicious and broken peers against a real RenderServer on loopback, in the
// spirit of memcached's t/issue_70.t and t/malicious-commands.t and Redis's
// protocol tests: bad lengths, over-long lines, unknown commands, messages
// out of order, truncated payloads, binary garbage, HTTP, wrong versions and
// tokens, connection churn. Every case checks the 5xx reply where the
// protocol has one, that the server closes the connection, that its log
// names the peer and the problem, and that a real client is served after.
// Sockets are plain POSIX with poll() deadlines, so no case can hang.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <functional>
#include <limits>
#include <optional>
#include <pcg_random.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "client/net/render_client.h"
#include "core/protocol/protocol.h"
#include "server/farm/render_server.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

using namespace std::chrono_literals;
using protocol::Code;
using protocol::Message;
using Clock = std::chrono::steady_clock;

constexpr auto kReplyTimeout = 3s;   // a reply the server owes us
constexpr auto kReadyTimeout = 10s;  // a good client connects and builds its scene
const char* const kToken = "s3cret";

// A floor under a lamp: renders in microseconds, and not black.
Scene tiny_scene() {
  Scene s;
  test::add_floor(s, 0, 0, 2, 0, test::add_material(s, test::diffuse_material({0.8f, 0.8f, 0.8f})));
  s.lights = {PointLight{"lamp", {0, 0, 2}, {5, 5, 5}}};
  return s;
}

RenderParams tiny_frame() {
  RenderParams p;
  p.width = p.height = 8;
  p.block_width = p.block_height = 4;
  p.camera = CameraView{{0, -3, 3}, {0, 0, 0}, {0, 0, 1}, 45};
  return p;
}

// A peer that writes exactly the bytes a test gives it. Non-blocking, every
// wait bounded by poll().
class RawPeer {
 public:
  explicit RawPeer(uint16_t port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(port);
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0;
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
  }
  ~RawPeer() { close(); }
  RawPeer(const RawPeer&) = delete;
  RawPeer& operator=(const RawPeer&) = delete;

  bool connected() const { return connected_; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  // Closing with SO_LINGER 0 sends a reset instead of a FIN.
  void reset() {
    const linger hard{1, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_LINGER, &hard, sizeof hard);
    close();
  }
  void shutdown_write() { ::shutdown(fd_, SHUT_WR); }

  // The peer's name as the server logs it: "127.0.0.1:<port>".
  std::string name() const {
    sockaddr_in local{};
    socklen_t size = sizeof local;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &size);
    return "127.0.0.1:" + std::to_string(ntohs(local.sin_port));
  }

  // Sends until done, an error (the server may close first) or the deadline.
  size_t send(std::string_view bytes) {
    const auto deadline = Clock::now() + kReplyTimeout;
    size_t sent = 0;
    while (sent < bytes.size() && wait(POLLOUT, deadline)) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n < 0 && errno != EAGAIN && errno != EINTR) break;
      if (n > 0) sent += static_cast<size_t>(n);
    }
    return sent;
  }
  void send(const Message& m) { send(protocol::format(m)); }

  // The next message, or nullopt if the connection closed or the time ran out.
  std::optional<Message> read(Clock::duration timeout = kReplyTimeout) {
    const auto deadline = Clock::now() + timeout;
    while (true) {
      if (std::optional<Message> m = parser_.next()) return m;
      if (closed_ || !receive(deadline)) return std::nullopt;
    }
  }

  // The first 5xx, skipping what comes before it (OK, scene messages).
  std::optional<Message> read_error() {
    while (std::optional<Message> m = read()) {
      if (protocol::is_error(m->code)) return m;
    }
    return std::nullopt;
  }

  // True once the server has closed (FIN or reset) within the timeout.
  bool closed_by_server(Clock::duration timeout = kReplyTimeout) {
    const auto deadline = Clock::now() + timeout;
    while (!closed_ && receive(deadline)) {
    }
    return closed_;
  }

  // Says HELLO and acknowledges the scene up to INIT, like a real client.
  bool handshake(const std::string& token = {}) {
    send(protocol::make_hello(token));
    while (std::optional<Message> m = read()) {
      if (m->code != Code::kOk) send(protocol::make_ok());
      if (m->code == Code::kInit) return true;
    }
    return false;
  }

 private:
  bool wait(short events, Clock::time_point deadline) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd_, events, 0};
    return ::poll(&p, 1, static_cast<int>(left.count())) > 0;
  }

  // Reads what has arrived into the parser; false on timeout.
  bool receive(Clock::time_point deadline) {
    if (!wait(POLLIN, deadline)) return false;
    char buffer[65536];
    const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) closed_ = true;
    if (n > 0) parser_.feed(std::string_view(buffer, static_cast<size_t>(n)));
    return true;
  }

  int fd_;
  bool connected_ = false;
  bool closed_ = false;
  protocol::MessageParser parser_;
};

// A real client on a thread; it returns when the server says QUIT.
class GoodClient {
 public:
  GoodClient(uint16_t port, const std::string& token) {
    thread_ = std::thread([this, port, token] {
      ClientOptions options;
      options.port = port;
      options.token = token;
      exit_code_ = run_client(options, log_);
    });
  }
  ~GoodClient() { join(); }
  int join() {
    if (thread_.joinable()) thread_.join();
    return exit_code_;
  }
  std::string log() const { return log_.str(); }

 private:
  std::thread thread_;
  int exit_code_ = -1;
  std::ostringstream log_;
};

// The server renders a frame with a new client: it still works.
void expect_serves_a_frame(RenderServer& server, size_t ready_clients) {
  ASSERT_TRUE(server.wait_for_ready_clients(ready_clients, kReadyTimeout)) << "client not ready";
  const uint32_t id = server.begin_frame(tiny_frame());
  const std::optional<FrameImage> image = server.wait_frame(id, kReadyTimeout);
  ASSERT_TRUE(image.has_value()) << "frame not done";
  EXPECT_GT(*std::max_element(image->rgb().begin(), image->rgb().end()), 0.0f) << "black frame";
}

// True if one log line names `peer` (not a longer port) and mentions `problem`.
bool log_names(const std::string& log, const std::string& peer, const std::string& problem) {
  std::istringstream lines(log);
  for (std::string line; std::getline(lines, line);) {
    const size_t at = line.find(peer);
    const size_t end = at + peer.size();
    const bool names_peer =
        at != std::string::npos && (end == line.size() || !std::isdigit(line[end]));
    if (names_peer && line.find(problem) != std::string::npos) return true;
  }
  return false;
}

enum class Before {
  kNothing,    // the abuse is the first thing sent
  kHello,      // after HELLO, while the server sends the scene
  kHandshake,  // after the whole scene and INIT are acknowledged
};

struct Abuse {
  const char* name;
  Before before;
  std::string bytes;
  std::optional<Code> reply;  // nullopt: the peer gave the server no chance to answer
  std::string logged;         // what the log line says besides the peer
  bool half_close = false;    // shutdown(SHUT_WR) after the bytes
  bool token = false;         // the server asks for kToken
};

std::ostream& operator<<(std::ostream& out, const Abuse& abuse) {
  return out << abuse.name;
}

std::string line_of(const Message& m) {
  return protocol::format(m);
}

std::string render_line() {
  protocol::RenderJob job;
  job.params = tiny_frame();
  return line_of(protocol::make_render(job));
}

// Random bytes with no newline until `newline_at`, starting with a byte
// that is not printable, so that the reply and its reason are known.
std::string garbage(size_t size, size_t newline_at) {
  pcg32 rng(7);
  std::string bytes(size, '\0');
  for (char& c : bytes) {
    c = static_cast<char>(rng(256));
    if (c == '\n') c = '\x01';
  }
  bytes[0] = '\x80';
  bytes[newline_at] = '\n';
  return bytes;
}

std::string repeat(std::string_view unit, size_t times) {
  std::string out;
  for (size_t i = 0; i < times; ++i) out += unit;
  return out;
}

const std::string kTooLong = "longer than the limit";
const std::string kOverLimit = "exceeds the limit";
const std::string kNotCode = "expected a 3-digit code";
const std::string kUnprintable = "is not printable ASCII";

const std::vector<Abuse> kLengths = {
    {"Negative", Before::kNothing, "200 VERTICES raw 1 -1\n", Code::kBadLine,
     "negative payload length"},
    {"TwoToThe63", Before::kNothing, "200 VERTICES raw 1 9223372036854775808\n", Code::kLimit,
     kOverLimit},
    {"TwoToThe64", Before::kNothing, "200 VERTICES raw 1 18446744073709551616\n", Code::kLimit,
     kOverLimit},
    {"ThirtyDigits", Before::kHandshake, "400 BLOCK 1 0 0 999999999999999999999999999999\n",
     Code::kLimit, kOverLimit},
    {"JustOverTheLimit", Before::kHandshake, "400 BLOCK 1 0 0 1073741825\n", Code::kLimit,
     kOverLimit},
    {"NonNumeric", Before::kNothing, "200 VERTICES raw 1 abc\n", Code::kBadLine,
     "not a decimal number"},
    {"Hex", Before::kNothing, "200 VERTICES raw 1 0x10\n", Code::kBadLine, "not a decimal number"},
    {"Exponent", Before::kHandshake, "400 BLOCK 1 0 0 1e3\n", Code::kBadLine,
     "not a decimal number"},
    {"PlusSign", Before::kNothing, "200 VERTICES raw 1 +5\n", Code::kBadLine,
     "not a decimal number"},
    {"Missing", Before::kNothing, "200 VERTICES raw 12\n", Code::kBadLine, "missing <LGT>"},
    {"MissingAfterArguments", Before::kHandshake, "400 BLOCK 1 0 0\n", Code::kBadLine,
     "missing <LGT>"},
    {"Empty", Before::kHandshake, "400 BLOCK 1 0 0 \n", Code::kBadLine, "empty token"},
};

const std::vector<Abuse> kLongLines = {
    // memcached issue 70: a huge request must be refused, not buffered.
    {"HundredKilobytesWithoutNewline", Before::kNothing, std::string(100000, 'A'), Code::kLimit,
     kTooLong},
    {"HundredKilobytesAfterHandshake", Before::kHandshake, std::string(100000, '4'), Code::kLimit,
     kTooLong},
    {"OneByteOverTheLimit", Before::kNothing, "OK " + std::string(4094, 'x') + "\n", Code::kLimit,
     kTooLong},
    {"LongHelloToken", Before::kNothing, "100 HELLO 3 " + std::string(5000, 't') + "\n",
     Code::kLimit, kTooLong},
    // 4096 bytes is allowed: this one is refused for its place, not its size.
    {"AtTheLimitIsNotTooLong", Before::kNothing, "OK " + std::string(4093, 'x') + "\n",
     Code::kBadSequence, "expected HELLO, got OK"},
};

const std::vector<Abuse> kUnknownCommands = {
    {"UnknownCode", Before::kNothing, "999 WHAT\n", Code::kBadLine, "unknown code 999"},
    {"UnknownCodeAfterHandshake", Before::kHandshake, "299 WHAT\n", Code::kBadLine,
     "unknown code 299"},
    {"CodeZero", Before::kNothing, "000 OK\n", Code::kBadLine, "unknown code 000"},
    {"WordWithoutCode", Before::kNothing, "HELLO 3\n", Code::kBadLine, kNotCode},
    {"LowerCaseWord", Before::kNothing, "100 hello 1\n", Code::kBadLine, "is HELLO, not"},
    {"WrongWordForCode", Before::kNothing, "100 VERTICES 1\n", Code::kBadLine, "is HELLO, not"},
    {"MemcachedGet", Before::kNothing, "get foo\r\n", Code::kBadLine, kNotCode},
    {"MemcachedStats", Before::kHandshake, "stats\r\n", Code::kBadLine, kNotCode},
    {"RedisInline", Before::kNothing, "*1\r\n$4\r\nPING\r\n", Code::kBadLine, kNotCode},
    {"DoubleSpace", Before::kNothing, "100  HELLO 3\n", Code::kBadLine, "is HELLO, not"},
    {"TrailingSpace", Before::kNothing, "100 HELLO 3 \n", Code::kBadLine, "empty token"},
    {"EmptyLine", Before::kNothing, "\n", Code::kBadLine, "empty line"},
    {"EmptyLineCrLf", Before::kHandshake, "\r\n", Code::kBadLine, "empty line"},
};

const std::vector<Abuse> kOutOfOrder = {
    {"OkBeforeHello", Before::kNothing, "OK\n", Code::kBadSequence, "expected HELLO, got OK"},
    {"InitFromClient", Before::kNothing, "210 INIT 8 8 4 4\n", Code::kBadSequence,
     "expected HELLO, got 210 INIT"},
    // Before HELLO no payload is allowed at all (nothing is buffered for it).
    {"SceneFromClient", Before::kNothing, "200 VERTICES raw 12 12\n" + std::string(12, '\0'),
     Code::kLimit, "exceeds the limit of 0 bytes"},
    {"DoneBeforeHello", Before::kNothing, "401 DONE 0\n", Code::kBadSequence,
     "expected HELLO, got 401 DONE"},
    {"BlockBeforeInit", Before::kHello, "400 BLOCK 1 0 0 0\n", Code::kBadSequence,
     "expected OK, got 400 BLOCK"},
    {"RenderFromClient", Before::kHandshake, render_line(), Code::kBadSequence,
     "unexpected RENDER"},
    {"HelloTwice", Before::kHandshake, "100 HELLO 3\n", Code::kBadSequence, "unexpected HELLO"},
    {"OkWhileRendering", Before::kHandshake, "OK\n", Code::kBadSequence, "unexpected OK"},
    {"BlockForAFrameNeverAsked", Before::kHandshake, "400 BLOCK 77 0 0 0\n", Code::kBadSequence,
     "never asked for"},
    {"BlockWithBadFrame", Before::kHandshake, "400 BLOCK x 0 0 0\n", Code::kBadLine,
     "BLOCK frame: \"x\" is not an unsigned 32-bit integer"},
    {"HelloAndGarbageInOneWrite", Before::kNothing, "100 HELLO 3\nGARBAGE\n", Code::kBadLine,
     kNotCode},
    {"TenThousandLines", Before::kNothing, repeat("OK\n", 10000), Code::kBadSequence,
     "expected HELLO, got OK"},
};

const std::vector<Abuse> kTruncated = {
    {"PayloadBeforeHello", Before::kNothing, "200 VERTICES raw 1000 1000\n" + std::string(10, '\0'),
     Code::kLimit, "exceeds the limit of 0 bytes", true},
    {"BlockPayload", Before::kHandshake, "400 BLOCK 1 0 0 4096\n" + std::string(100, '\0'),
     std::nullopt, "disconnected", true},
    {"HalfALine", Before::kNothing, "100 HEL", std::nullopt, "disconnected", true},
    {"TlsClientHello", Before::kNothing,
     std::string("\x16\x03\x01\x00\xa5\x01\x00\x00\xa1\x03\x03", 11), std::nullopt, "disconnected",
     true},
};

const std::vector<Abuse> kBinary = {
    {"NulBytes", Before::kNothing, std::string("\0\0\0\n", 4), Code::kBadLine,
     "byte 0x00 at column 1"},
    {"NulInHello", Before::kNothing, std::string("100 HELLO 3\0\n", 13), Code::kBadLine,
     "byte 0x00 at column 12"},
    {"HighBitBytes", Before::kNothing, "100 HELLO 3 \xff\xfe\n", Code::kBadLine,
     "byte 0xFF at column 13"},
    {"BareCarriageReturn", Before::kNothing, "100 HELLO\r1\n", Code::kBadLine, "byte 0x0D"},
    {"Garbage", Before::kNothing, garbage(4096, 100), Code::kBadLine, kUnprintable},
    {"GarbageAfterHandshake", Before::kHandshake, garbage(4096, 300), Code::kBadLine, kUnprintable},
    {"GarbageWithoutNewline", Before::kNothing, garbage(8192, 8000), Code::kLimit, kTooLong},
};

const std::vector<Abuse> kHttp = {
    {"Get", Before::kNothing, "GET / HTTP/1.1\r\nHost: localhost\r\n\r\n", Code::kBadLine,
     kNotCode},
    {"PostWithBody", Before::kNothing, "POST /render HTTP/1.0\r\nContent-Length: 5\r\n\r\nhello",
     Code::kBadLine, kNotCode},
    {"Connect", Before::kNothing, "CONNECT 127.0.0.1:80 HTTP/1.1\r\n\r\n", Code::kBadLine,
     kNotCode},
    {"GetAfterHandshake", Before::kHandshake, "GET /status HTTP/1.1\r\n\r\n", Code::kBadLine,
     kNotCode},
};

const std::vector<Abuse> kVersions = {
    {"One", Before::kNothing, "100 HELLO 1\n", Code::kBadVersion,
     "protocol version 1 not supported (this server speaks 3)"},
    {"Two", Before::kNothing, "100 HELLO 2\n", Code::kBadVersion, "protocol version 2"},
    {"Four", Before::kNothing, "100 HELLO 4\n", Code::kBadVersion, "protocol version 4"},
    {"Zero", Before::kNothing, "100 HELLO 0\n", Code::kBadVersion, "protocol version 0"},
    {"Negative", Before::kNothing, "100 HELLO -1\n", Code::kBadVersion, "protocol version -1"},
    {"TwoToThe63", Before::kNothing, "100 HELLO 9223372036854775808\n", Code::kBadLine,
     "is not an integer"},
    {"NotANumber", Before::kNothing, "100 HELLO one\n", Code::kBadLine, "is not an integer"},
    {"Decimal", Before::kNothing, "100 HELLO 3.0\n", Code::kBadLine, "is not an integer"},
    {"Missing", Before::kNothing, "100 HELLO\n", Code::kBadLine, "wrong argument count"},
    {"ExtraArgument", Before::kNothing, "100 HELLO 3 token extra\n", Code::kBadLine,
     "wrong argument count"},
    {"MissingToken", Before::kNothing, "100 HELLO 3\n", Code::kBadAuth, "wrong or missing token",
     false, true},
    {"WrongToken", Before::kNothing, "100 HELLO 3 guess\n", Code::kBadAuth,
     "wrong or missing token", false, true},
    {"TokenPrefix", Before::kNothing, "100 HELLO 3 s3cre\n", Code::kBadAuth,
     "wrong or missing token", false, true},
};

const std::vector<Abuse> kPeerErrors = {
    // The receiver of a 5xx does not reply; the server just closes.
    {"ErrorBeforeHello", Before::kNothing, "500 ERROR boom\n", std::nullopt, "reported: boom"},
    {"ErrorDuringScene", Before::kHello, "502 BADPAYLOAD bad faces\n", std::nullopt,
     "reported: bad faces"},
    {"ErrorWhileRendering", Before::kHandshake, "506 LIMIT out of memory\n", std::nullopt,
     "reported: out of memory"},
};

class ProtocolAbuse : public ::testing::TestWithParam<Abuse> {};

// Gets the connection to where the abuse is sent.
void prepare(RawPeer& peer, Before before, bool token) {
  if (before == Before::kHello) {
    peer.send(protocol::make_hello(token ? kToken : ""));
    ASSERT_TRUE(peer.read().has_value()) << "no OK to HELLO";
  } else if (before == Before::kHandshake) {
    ASSERT_TRUE(peer.handshake(token ? kToken : "")) << "handshake failed";
  }
}

void send_abuse(RawPeer& peer, const Abuse& abuse) {
  ASSERT_TRUE(peer.connected());
  prepare(peer, abuse.before, abuse.token);
  peer.send(abuse.bytes);
  if (abuse.half_close) peer.shutdown_write();
  if (abuse.reply) {
    const std::optional<Message> reply = peer.read_error();
    ASSERT_TRUE(reply.has_value()) << "no 5xx reply";
    EXPECT_EQ(reply->code, *abuse.reply) << protocol::free_text(*reply);
  } else {
    // What the server sent before the abuse (OK, scene messages) may still
    // arrive; a 5xx may not.
    const std::optional<Message> reply = peer.read_error();
    EXPECT_FALSE(reply.has_value()) << "unexpected reply " << protocol::format_header(*reply);
  }
  EXPECT_TRUE(peer.closed_by_server()) << "the server keeps the connection open";
}

// One case against a fresh server: the abuse, then a good client's frame.
void run_abuse(const Abuse& abuse) {
  std::ostringstream log;
  std::string peer_name;
  std::optional<GoodClient> good;
  {
    ServerOptions options;
    options.init = tiny_frame();
    if (abuse.token) options.token = kToken;
    RenderServer server(tiny_scene(), options, log);
    {
      RawPeer peer(server.port());
      peer_name = peer.name();
      send_abuse(peer, abuse);
    }
    good.emplace(server.port(), options.token);
    expect_serves_a_frame(server, 1);
  }  // QUIT
  EXPECT_EQ(good->join(), 0) << good->log();
  EXPECT_TRUE(log_names(log.str(), peer_name, abuse.logged))
      << "no log line names " << peer_name << " and \"" << abuse.logged << "\":\n"
      << log.str();
}

TEST_P(ProtocolAbuse, RefusedClosedLoggedAndServerStillServes) {
  run_abuse(GetParam());
}

std::string case_name(const ::testing::TestParamInfo<Abuse>& info) {
  return info.param.name;
}

INSTANTIATE_TEST_SUITE_P(Lengths, ProtocolAbuse, ::testing::ValuesIn(kLengths), case_name);
INSTANTIATE_TEST_SUITE_P(LongLines, ProtocolAbuse, ::testing::ValuesIn(kLongLines), case_name);
INSTANTIATE_TEST_SUITE_P(UnknownCommands, ProtocolAbuse, ::testing::ValuesIn(kUnknownCommands),
                         case_name);
INSTANTIATE_TEST_SUITE_P(OutOfOrder, ProtocolAbuse, ::testing::ValuesIn(kOutOfOrder), case_name);
INSTANTIATE_TEST_SUITE_P(Truncated, ProtocolAbuse, ::testing::ValuesIn(kTruncated), case_name);
INSTANTIATE_TEST_SUITE_P(Binary, ProtocolAbuse, ::testing::ValuesIn(kBinary), case_name);
INSTANTIATE_TEST_SUITE_P(Http, ProtocolAbuse, ::testing::ValuesIn(kHttp), case_name);
INSTANTIATE_TEST_SUITE_P(Versions, ProtocolAbuse, ::testing::ValuesIn(kVersions), case_name);
INSTANTIATE_TEST_SUITE_P(PeerErrors, ProtocolAbuse, ::testing::ValuesIn(kPeerErrors), case_name);

// Connection churn: 200 connections, 50 open at a time, each doing a little
// (nothing, half a line, a whole HELLO, garbage) and then closing or
// resetting. The server must forget every one of them and still serve.
TEST(ProtocolAbuseChurn, TwoHundredConnectionsOpenAndClose) {
  std::ostringstream log;
  std::optional<GoodClient> good;
  {
    ServerOptions options;
    options.init = tiny_frame();
    RenderServer server(tiny_scene(), options, log);
    for (int batch = 0; batch < 4; ++batch) {
      std::vector<std::unique_ptr<RawPeer>> peers;
      for (int i = 0; i < 50; ++i) {
        peers.push_back(std::make_unique<RawPeer>(server.port()));
        ASSERT_TRUE(peers.back()->connected());
        static const char* const kSent[] = {"", "100 HEL", "100 HELLO 3\n", "\x80\x81\n"};
        peers.back()->send(kSent[i % 4]);
      }
      for (size_t i = 0; i < peers.size(); ++i) {
        if (i % 3 == 0)
          peers[i]->reset();
        else
          peers[i]->close();
      }
    }
    const auto deadline = Clock::now() + kReplyTimeout;
    while (!server.clients().empty() && Clock::now() < deadline) std::this_thread::sleep_for(5ms);
    EXPECT_TRUE(server.clients().empty()) << server.clients().size() << " connections remain";
    good.emplace(server.port(), "");
    expect_serves_a_frame(server, 1);
  }
  EXPECT_EQ(good->join(), 0) << good->log();
}

// Peers that connect and say nothing, or say HELLO and never read, must
// not keep a good client from being served.
TEST(ProtocolAbuseChurn, SilentAndNonReadingPeersDoNotBlockOthers) {
  std::ostringstream log;
  std::optional<GoodClient> good;
  {
    ServerOptions options;
    options.init = tiny_frame();
    RenderServer server(tiny_scene(), options, log);
    RawPeer silent(server.port());
    RawPeer deaf(server.port());
    deaf.send("100 HELLO 3\n");
    good.emplace(server.port(), "");
    expect_serves_a_frame(server, 1);
    silent.close();
    deaf.close();
  }
  EXPECT_EQ(good->join(), 0) << good->log();
}

// ---- A BLOCK of a frame the peer was given, with a bad variance ----

// A peer that takes its blocks and answers the first with `bad` (made from a
// well-formed BLOCK of that block): refused with 502 and the reason, logged,
// and the frame completes with a good client.
void run_bad_block(const std::function<void(protocol::BlockResult&, Message&)>& bad,
                   const std::string& reason) {
  std::ostringstream log;
  std::string peer_name;
  std::optional<GoodClient> good;
  {
    ServerOptions options;
    options.init = tiny_frame();
    RenderServer server(tiny_scene(), options, log);
    RawPeer peer(server.port());
    peer_name = peer.name();
    ASSERT_TRUE(peer.handshake());
    ASSERT_TRUE(server.wait_for_ready_clients(1, kReadyTimeout));
    const uint32_t id = server.begin_frame(tiny_frame());
    const std::optional<Message> render = peer.read();
    ASSERT_TRUE(render && render->code == Code::kRender);
    const std::optional<Message> assign = peer.read();
    ASSERT_TRUE(assign && assign->code == Code::kAssign);
    const BlockGrid grid = block_grid(tiny_frame());
    const uint32_t block = protocol::parse_assign(*assign, grid).blocks.front();
    const uint32_t pixels = grid.block(block).pixel_count();
    protocol::BlockResult result{id, block, std::vector<float>(3 * pixels, 0.5f),
                                 std::vector<uint32_t>(pixels, 4),
                                 std::vector<float>(pixels, 0.01f)};
    Message m = protocol::make_block(result);
    bad(result, m);
    peer.send(m);
    const std::optional<Message> error = peer.read_error();
    ASSERT_TRUE(error.has_value());
    EXPECT_EQ(error->code, Code::kBadPayload);
    EXPECT_NE(std::string(protocol::free_text(*error)).find(reason), std::string::npos)
        << protocol::free_text(*error);
    EXPECT_TRUE(peer.closed_by_server());
    good.emplace(server.port(), options.token);
    ASSERT_TRUE(server.wait_frame(id, kReadyTimeout).has_value()) << "the frame did not complete";
  }
  EXPECT_EQ(good->join(), 0) << good->log();
  EXPECT_TRUE(log_names(log.str(), peer_name, reason)) << log.str();
}

TEST(ProtocolAbuseVariance, NotANumber) {
  run_bad_block(
      [](protocol::BlockResult& r, Message& m) {
        r.variance[1] = std::numeric_limits<float>::quiet_NaN();
        m = protocol::make_block(r);
      },
      "variance nan of pixel 1 is not finite and >= 0");
}

TEST(ProtocolAbuseVariance, Negative) {
  run_bad_block(
      [](protocol::BlockResult& r, Message& m) {
        r.variance[3] = -1e-3f;
        m = protocol::make_block(r);
      },
      "variance -0.001 of pixel 3 is not finite and >= 0");
}

TEST(ProtocolAbuseVariance, OfASingleSample) {
  run_bad_block(
      [](protocol::BlockResult& r, Message& m) {
        r.samples[2] = 1;
        m = protocol::make_block(r);
      },
      "variance 0.01 of pixel 2 from 1 sample(s): an estimate needs two");
}

// Every pixel of 4 samples: radiance and variances, without the variances.
TEST(ProtocolAbuseVariance, Missing) {
  run_bad_block(
      [](protocol::BlockResult& r, Message& m) { m.payload.resize(12 * r.samples.size()); },
      "block of spp 4 (16 bytes per pixel)");
}

// ---- Server bugs these cases exposed, fixed: the cases stay ----

// Frame ids start at 1, yet RenderServer::Impl::on_block drops a BLOCK for
// frame 0 as a late block of an earlier frame (frame_id <= last_frame_id_
// holds for 0 <= 0): a client may send BLOCK 0 before any frame, and gets
// neither 503 BADSEQUENCE nor a close, only silence.
TEST(ProtocolAbuseBugs, BlockForFrameZeroBeforeAnyFrameIsRefused) {
  run_abuse({"BlockForFrameZero", Before::kHandshake, "400 BLOCK 0 0 0 0\n", Code::kBadSequence,
             "never asked for"});
}

// Hardening: before HELLO only HELLO is acceptable, yet a payload line is
// refused only once its whole payload has arrived (the parser returns
// complete messages), so an unauthenticated peer makes the server hold up
// to Limits::max_payload (1 GiB) per connection, with no limit on
// connections or idle time. Here 64 KiB of an announced 1 GiB get no reply.
TEST(ProtocolAbuseBugs, PayloadBeforeHelloIsRefusedBeforeItIsBuffered) {
  run_abuse({"HugePayloadBeforeHello", Before::kNothing,
             "200 VERTICES raw 1073741824 1073741824\n" + std::string(65536, '\0'), Code::kLimit,
             "exceeds the limit of 0 bytes"});
}

}  // namespace
}  // namespace dtracer
