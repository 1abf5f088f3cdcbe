#include "server/farm/render_server.h"

#include <array>
#include <atomic>
#include <boost/thread/condition_variable.hpp>
#include <boost/thread/mutex.hpp>
#include <boost/thread/thread.hpp>
#include <charconv>
#include <cstdio>
#include <deque>
#include <map>
#include <optional>

#include "core/protocol/scene_codec.h"
#include "core/util/asio.h"
#include "server/farm/block_scheduler.h"
#include "server/farm/link.h"

namespace dtracer {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using protocol::Code;
using protocol::Message;
using protocol::ProtocolError;
using MessagePtr = std::shared_ptr<const Message>;
using Clock = std::chrono::steady_clock;
using Send = BlockScheduler::Send;
using Receipt = BlockScheduler::Receipt;

// Writes go out in chunks of at most this; each one the kernel takes counts
// as the peer's progress.
constexpr size_t kWriteChunk = size_t{64} << 10;

// Compares without an early exit, so the time taken does not reveal how many
// leading bytes of a guessed token were right.
bool constant_time_equal(std::string_view a, std::string_view b) {
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  const size_t n = std::max(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? a[i] : 0;
    const unsigned char y = i < b.size() ? b[i] : 0;
    diff |= x ^ y;
  }
  return diff == 0;
}

// A PILOT or BLOCK for a block the sender was never given.
[[noreturn]] void throw_not_owned(const char* what, uint32_t block) {
  throw ProtocolError(Code::kBadSequence, std::string(what) + " " + std::to_string(block) +
                                              " is not this client's to render");
}

// "3 7 11" (the first few of many, and how many more).
std::string block_list_text(const std::vector<uint32_t>& blocks) {
  constexpr size_t kShown = 8;
  std::string text;
  for (size_t i = 0; i < std::min(blocks.size(), kShown); ++i) {
    text += (i ? " " : "") + std::to_string(blocks[i]);
  }
  if (blocks.size() > kShown) text += " and " + std::to_string(blocks.size() - kShown) + " more";
  return text;
}

class Logger {
 public:
  explicit Logger(std::ostream& out) : out_(out) {}
  void line(const std::string& text) {
    boost::lock_guard<boost::mutex> lock(mutex_);
    out_ << utc_timestamp(std::chrono::system_clock::now()) << " dtracer_server: " << text
         << std::endl;
  }

 private:
  std::ostream& out_;
  boost::mutex mutex_;
};

// "host:port", with an IPv6 address in brackets.
std::string host_port(const std::string& host, uint16_t port) {
  const bool v6 = host.find(':') != std::string::npos;
  return (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

// Binds and listens on the first address `host` resolves to that takes
// `port`; the error names both.
void listen_on(tcp::acceptor& acceptor, const std::string& host, uint16_t port) {
  const auto fail = [&](const boost::system::error_code& error) {
    throw std::runtime_error("cannot listen on " + host_port(host, port) + ": " + error.message());
  };
  boost::system::error_code error;
  tcp::resolver resolver(acceptor.get_executor());
  const tcp::resolver::results_type endpoints = resolver.resolve(
      host, std::to_string(port), tcp::resolver::passive | tcp::resolver::numeric_service, error);
  if (error) fail(error);
  for (const auto& entry : endpoints) {
    boost::system::error_code ignored;
    acceptor.close(ignored);
    if (acceptor.open(entry.endpoint().protocol(), error)) continue;
    acceptor.set_option(tcp::acceptor::reuse_address(true), ignored);
    if (acceptor.bind(entry.endpoint(), error)) continue;
    if (!acceptor.listen(asio::socket_base::max_listen_connections, error)) return;
  }
  fail(error ? error : asio::error::host_not_found);
}

}  // namespace

void check_listen(const std::string& host, uint16_t port) {
  asio::io_context io;
  tcp::acceptor acceptor(io);
  listen_on(acceptor, host, port);
}

class Connection;

class RenderServer::Impl {
 public:
  Impl(const Scene& scene, const ServerOptions& options, std::ostream& log);
  ~Impl();

  uint16_t port() const { return port_; }
  std::vector<ClientStatus> clients() const;
  void stop(const std::string& why, int signal);
  bool wait_for_ready_clients(size_t count, std::chrono::milliseconds timeout);
  uint32_t begin_frame(const RenderParams& params, BlockCallback on_block);
  std::optional<FrameImage> wait_frame(uint32_t id, std::chrono::milliseconds timeout);
  FrameImage render_frame(const RenderParams& params, BlockCallback on_block);

  // Called by connections, on the network thread.
  const ServerOptions& options() const { return options_; }
  const std::vector<MessagePtr>& scene_messages() const { return scene_messages_; }
  const std::string& scene_id() const { return scene_id_; }
  const MessagePtr& scene_announcement() const { return scene_announcement_; }
  Logger& log() { return log_; }
  void on_ready(Connection& connection);
  void on_block(Connection& connection, const Message& message);
  void on_pilot(Connection& connection, const Message& message);
  // A peer address that broke the protocol: after max_failures of them it is
  // turned away (Flamenco's blocklist: a client that keeps failing keeps
  // costing the farm its blocks).
  void count_failure(const std::string& address) {
    boost::lock_guard<boost::mutex> lock(mutex_);
    if (!address.empty()) ++failures_[address];
  }
  void on_lost(Connection& connection);

 private:
  struct Peer {
    std::shared_ptr<Connection> connection;
    std::string address;
    bool ready = false;
    uint64_t blocks = 0;  // blocks it delivered, all frames
    Clock::time_point last_block{};
  };
  // The frame in progress: its scheduler decides, this side sends and assembles.
  struct Frame {
    Frame(uint32_t id, const RenderParams& params, BlockCallback callback)
        : schedule(id, params), image(params.width, params.height), on_block(std::move(callback)) {}
    BlockScheduler schedule;
    FrameImage image;
    BlockCallback on_block;
    MessagePtr minima;  // encoded once for all its clients, when the scheduler first sends it
    // Per client of a time-limited frame: what its BLOCKs brought, and when.
    std::map<uint64_t, Delivery> delivered;
    // When its first RENDER went out: a time limit counts from there.
    std::optional<Clock::time_point> started;
    double elapsed() const {
      return started ? std::chrono::duration<double>(Clock::now() - *started).count() : 0.0;
    }
  };

  void accept_next();
  void quit_all(const std::string& why);                     // network thread
  void throw_if_stopped() const;                             // mutex held
  void send_all(const std::vector<Send>& sends);             // mutex held
  void arm_overdue(uint32_t frame, double seconds);          // mutex held
  void send_to(uint64_t connection_id, MessagePtr message);  // mutex held
  Frame* frame_for(const Message& message);                  // mutex held
  std::vector<uint64_t> ready_clients() const;               // mutex held; in id order

  ServerOptions options_;
  Logger log_;
  std::vector<MessagePtr> scene_messages_;  // encoded and packed once, shared by every connection
  std::string scene_id_;
  MessagePtr scene_announcement_;  // 212 SCENE <id>
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_;
  tcp::acceptor acceptor_;
  asio::signal_set signals_;
  uint16_t port_ = 0;
  std::atomic<uint64_t> next_connection_id_{1};
  boost::thread network_thread_;

  mutable boost::mutex mutex_;
  boost::condition_variable changed_;
  std::map<uint64_t, Peer> peers_;
  std::map<std::string, uint32_t> failures_;  // protocol failures per peer address
  std::optional<Frame> frame_;
  uint32_t last_frame_id_ = 0;
  std::optional<ServerStopped> stopped_;
  bool quitting_ = false;  // QUIT went to every client
};

// One client: reads and validates its messages, walks it through HELLO and
// the scene transfer, and keeps one write in flight. Network thread only.
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(RenderServer::Impl& server, tcp::socket socket, uint64_t id)
      : server_(server),
        socket_(std::move(socket)),
        parser_(before_hello(server.options().limits)),
        id_(id),
        peer_(describe_peer()),
        watchdog_(socket_.get_executor()) {}

  uint64_t id() const { return id_; }
  std::string address() const {
    boost::system::error_code error;
    const tcp::endpoint endpoint = socket_.remote_endpoint(error);
    return error ? std::string() : endpoint.address().to_string();
  }
  const std::string& peer() const { return peer_; }

  void start() {
    socket_.set_option(tcp::no_delay(true));
    if (server_.options().keepalive > 0) {
      const std::string error = configure_keepalive(socket_.native_handle(),
                                                    keepalive_after(server_.options().keepalive));
      if (!error.empty()) server_.log().line(peer_ + ": no TCP keepalive: " + error);
    }
    last_heard_ = last_progress_ = Clock::now();
    read_more();
    watch();
  }

  void send(MessagePtr message) {
    if (state_ == State::kClosed || quitting_) return;  // QUIT is the last message
    if (message->code == Code::kAssign) owe(*message);
    writes_.push_back(std::move(message));
    if (writes_.size() == 1) write_next();
  }

  // Sends the error line, then closes once it is written.
  void fail(const ProtocolError& error) {
    server_.log().line(peer_ + ": " + error.what());
    server_.count_failure(address());
    send(std::make_shared<const Message>(protocol::make_error(error)));
    close_after_writes_ = true;
    stop_reading_ = true;
  }

  // Turns a peer away before it is one of ours: one error line, then closed.
  void refuse(const std::string& why) {
    server_.log().line(peer_ + ": refused: " + why);
    auto self = shared_from_this();
    auto line =
        std::make_shared<std::string>(protocol::format(protocol::make_error(Code::kLimit, why)));
    asio::async_write(socket_, asio::buffer(*line),
                      [self, line](boost::system::error_code, size_t) {
                        boost::system::error_code ignored;
                        self->socket_.close(ignored);
                      });
  }

  void quit(const std::string& why) {
    if (close_after_writes_) return;  // one QUIT (or error line) is the last word
    send(std::make_shared<const Message>(protocol::make_quit(why)));
    close_after_writes_ = true;
    quitting_ = true;  // after send(): nothing is sent after QUIT
  }

 private:
  enum class State { kHello, kAnnounced, kScene, kInit, kReady, kClosed };

  // Before HELLO a peer has said nothing about itself: it may send no
  // payload at all, so it cannot make the server buffer one.
  static protocol::Limits before_hello(protocol::Limits limits) {
    limits.max_payload = 0;
    return limits;
  }

  std::string describe_peer() const {
    boost::system::error_code error;
    const tcp::endpoint endpoint = socket_.remote_endpoint(error);
    if (error) return "client " + std::to_string(id_);
    return endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
  }

  // A client that owes an answer (the scene's OKs, or a frame's blocks) and
  // says nothing for --client-timeout is taken for dead: closed, so its
  // blocks go to the others. An idle client may be silent for ever (TCP
  // keepalive notices a vanished host). While our bytes still move towards
  // the peer, it is busy reading them, not silent: a slow link is no reason.
  void watch() {
    const double timeout = server_.options().client_timeout;
    watchdog_.expires_after(std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(std::max(0.01, timeout / 4))));
    watchdog_.async_wait([self = shared_from_this(), timeout](boost::system::error_code error) {
      if (error || self->state_ == State::kClosed) return;
      self->note_acknowledged();
      const bool owes = self->outstanding_ > 0 || self->state_ == State::kAnnounced ||
                        self->state_ == State::kScene || self->state_ == State::kInit ||
                        self->state_ == State::kHello;
      // Once it renders, what S writes are short lines that a live client
      // answers with ALIVE within 200 ms: their bytes moving is no excuse.
      const Clock::time_point progress =
          self->state_ == State::kReady ? self->last_heard_ : self->last_progress_;
      if (const std::optional<double> silent =
              silent_too_long(owes, self->last_heard_, progress, Clock::now(), timeout)) {
        // Closed at once: a hung client may not read an error line either.
        self->server_.log().line(self->peer_ + ": silent for " + seconds(*silent) +
                                 " s while it owed " + self->owed() + "; dropped");
        return self->close();
      }
      self->watch();
    });
  }

  // The kernel's queue of our unacknowledged bytes shrinking means the peer
  // is reading what the socket's buffers already took from us.
  void note_acknowledged() {
    const std::optional<size_t> unacknowledged = unacknowledged_bytes(socket_.native_handle());
    if (!unacknowledged) return;
    if (*unacknowledged < unacknowledged_) last_progress_ = Clock::now();
    unacknowledged_ = *unacknowledged;
  }

  // What the peer owes, for the log line that drops it.
  std::string owed() const {
    switch (state_) {
      case State::kHello:
        return "HELLO";
      case State::kAnnounced:
        return "an answer to SCENE (OK or HAVE)";
      case State::kScene:
        return "an OK of the scene (message " + std::to_string(scene_step_) + " of " +
               std::to_string(server_.scene_messages().size()) + ", " +
               std::to_string(bytes_written_) + " bytes sent)";
      case State::kInit:
        return "an OK of INIT (it has the scene and builds it)";
      default:
        return "BLOCKs of frame " + std::to_string(owed_frame_) + " (" +
               std::to_string(outstanding_) + " ASSIGN(s) without DONE)";
    }
  }

  static std::string seconds(double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f", value);
    return text;
  }

  void owe(const Message& assign) {
    const uint32_t frame = protocol::frame_number(assign);  // ours: valid
    // The clock starts when a client that owed nothing starts to owe (then
    // ALIVE lines keep a slow client in). One that still owes an older
    // frame's blocks keeps its silence: a newer frame is no answer from it.
    if (outstanding_ == 0) last_heard_ = Clock::now();
    if (frame != owed_frame_) {
      owed_frame_ = frame;
      outstanding_ = 0;
    }
    ++outstanding_;
  }

  void read_more() {
    if (stop_reading_ || state_ == State::kClosed) return;
    socket_.async_read_some(asio::buffer(buffer_),
                            [self = shared_from_this()](boost::system::error_code error, size_t n) {
                              self->on_read(error, n);
                            });
  }

  void on_read(boost::system::error_code error, size_t n) {
    if (state_ == State::kClosed) return;
    if (error) {
      if (error != asio::error::operation_aborted && !(quitting_ && error == asio::error::eof)) {
        server_.log().line(
            peer_ + ": " +
            (error == asio::error::eof ? std::string("disconnected") : error.message()));
      }
      return close();
    }
    last_heard_ = Clock::now();
    try {
      parser_.feed(std::string_view(buffer_.data(), n));
      while (!stop_reading_) {
        std::optional<Message> message = parser_.next();
        if (!message) break;
        handle(*message);
      }
    } catch (const ProtocolError& bad_input) {
      return fail(bad_input);
    }
    read_more();
  }

  void handle(const Message& message) {
    if (quitting_) return;  // what it sent before it read QUIT is moot
    if (protocol::is_error(message.code)) {
      server_.log().line(peer_ + " reported: " + std::string(protocol::free_text(message)));
      stop_reading_ = true;
      return close();
    }
    switch (state_) {
      case State::kHello:
        return on_hello(message);
      case State::kAnnounced:
        return on_scene_answer(message);
      case State::kScene:
        protocol::expect_ok(message);
        return send_scene_step();
      case State::kInit:
        protocol::expect_ok(message);
        state_ = State::kReady;
        server_.log().line(peer_ + ": has the scene (" +
                           (scene_step_ == 0 ? std::string("it had it: nothing shipped")
                                             : std::to_string(bytes_written_) + " bytes sent") +
                           ")");
        return server_.on_ready(*this);
      case State::kReady:
        if (message.code == Code::kBlock) return server_.on_block(*this, message);
        if (message.code == Code::kPilot) return server_.on_pilot(*this, message);
        if (message.code == Code::kDone) {
          const uint32_t frame = protocol::parse_done(message);
          if (frame == owed_frame_ && outstanding_ > 0) --outstanding_;
          return;
        }
        if (message.code == Code::kAlive) return;  // its arrival is all it says
        throw ProtocolError(
            Code::kBadSequence,
            "unexpected " + std::string(protocol::word(message.code)) + " while rendering");
      case State::kClosed:
        return;
    }
  }

  void on_hello(const Message& message) {
    const protocol::Hello hello = protocol::parse_hello(message);
    if (hello.version != protocol::kVersion) {
      throw ProtocolError(Code::kBadVersion, "protocol version " + std::to_string(hello.version) +
                                                 " not supported (this server speaks " +
                                                 std::to_string(protocol::kVersion) + ")");
    }
    const std::string& token = server_.options().token;
    if (!token.empty() && !constant_time_equal(hello.token, token)) {
      throw ProtocolError(Code::kBadAuth, "wrong or missing token");
    }
    server_.log().line(peer_ + ": connected");
    parser_.set_max_payload(server_.options().limits.max_payload);
    send(std::make_shared<const Message>(protocol::make_ok()));
    state_ = State::kAnnounced;
    send(server_.scene_announcement());
  }

  // OK: send the scene; HAVE: it holds this scene already, INIT is next.
  void on_scene_answer(const Message& message) {
    if (message.code == Code::kHave) {
      if (protocol::parse_have(message) != server_.scene_id())
        throw ProtocolError(Code::kBadSequence, "HAVE names another scene than SCENE announced");
      state_ = State::kInit;
      send(std::make_shared<const Message>(protocol::make_init(server_.options().init)));
      return;
    }
    protocol::expect_ok(message);
    state_ = State::kScene;
    send_scene_step();
  }

  void send_scene_step() {
    const auto& scene = server_.scene_messages();
    if (scene_step_ < scene.size()) {
      send(scene[scene_step_++]);
      return;
    }
    state_ = State::kInit;
    send(std::make_shared<const Message>(protocol::make_init(server_.options().init)));
  }

  // Writes the front message a bounded chunk at a time, and counts every
  // chunk the peer's TCP stack takes as progress: a client on a slow link
  // reading a large scene message is not silent.
  void write_next() {
    const Message& message = *writes_.front();
    if (written_ == 0) current_header_ = protocol::format_header(message);
    const size_t header = current_header_.size();
    const asio::const_buffer head =
        asio::buffer(asio::buffer(current_header_) + std::min(written_, header), kWriteChunk);
    const asio::const_buffer body =
        asio::buffer(asio::buffer(message.payload) + (written_ > header ? written_ - header : 0),
                     kWriteChunk - head.size());
    socket_.async_write_some(std::array<asio::const_buffer, 2>{head, body},
                             [self = shared_from_this()](boost::system::error_code error,
                                                         size_t n) { self->on_written(error, n); });
  }

  void on_written(boost::system::error_code error, size_t n) {
    if (state_ == State::kClosed) return;
    if (error) {
      server_.log().line(peer_ + ": write failed after " + std::to_string(bytes_written_) +
                         " bytes (in " + std::string(protocol::word(writes_.front()->code)) +
                         "): " + error.message() + "; dropped");
      return close();
    }
    written_ += n;
    bytes_written_ += n;
    last_progress_ = Clock::now();
    if (written_ < current_header_.size() + writes_.front()->payload.size()) return write_next();
    written_ = 0;
    writes_.pop_front();
    if (!writes_.empty()) return write_next();
    if (!close_after_writes_) return;
    if (!quitting_) return close();
    // After QUIT the client may still be sending (a BLOCK, an ALIVE) until
    // it reads it; closing now would reset the connection under it before
    // it does. So: FIN after QUIT, and read until the client closes.
    boost::system::error_code ignored;
    socket_.shutdown(tcp::socket::shutdown_send, ignored);
  }

  void close() {
    if (state_ == State::kClosed) return;
    state_ = State::kClosed;
    boost::system::error_code ignored;
    watchdog_.cancel();
    socket_.shutdown(tcp::socket::shutdown_both, ignored);
    socket_.close(ignored);
    server_.on_lost(*this);
  }

  RenderServer::Impl& server_;
  tcp::socket socket_;
  protocol::MessageParser parser_;
  const uint64_t id_;
  const std::string peer_;
  State state_ = State::kHello;
  size_t scene_step_ = 0;
  std::array<char, 1 << 16> buffer_;
  std::deque<MessagePtr> writes_;
  std::string current_header_;
  size_t written_ = 0;          // bytes of the front message (header, then payload) written
  uint64_t bytes_written_ = 0;  // all messages
  size_t unacknowledged_ = 0;   // the kernel's count at the last watchdog tick
  bool close_after_writes_ = false;
  bool quitting_ = false;  // QUIT sent or on its way: reads are drained until the client closes
  bool stop_reading_ = false;
  // ASSIGNs of owed_frame_ not yet answered by a DONE (one DONE per
  // ASSIGN). A newer frame's ASSIGN makes the older ones moot.
  uint32_t owed_frame_ = 0;
  uint32_t outstanding_ = 0;
  Clock::time_point last_heard_;     // the last bytes read, or when it began to owe
  Clock::time_point last_progress_;  // the last bytes of ours the peer's side took
  asio::steady_timer watchdog_;
};

RenderServer::Impl::Impl(const Scene& scene, const ServerOptions& options, std::ostream& log)
    : options_(options),
      log_(log),
      work_(asio::make_work_guard(io_)),
      acceptor_(io_),
      signals_(io_) {
  listen_on(acceptor_, options.listen_address, options.port);
  port_ = acceptor_.local_endpoint().port();
  EncodedScene encoded = encode_scene(scene);
  log_.line("scene " + encoded.id + ": " + std::to_string(encoded.messages.size()) + " messages, " +
            std::to_string(encoded.wire_bytes()) + " bytes to send");
  scene_id_ = encoded.id;
  scene_announcement_ = std::make_shared<const Message>(protocol::make_scene(encoded.id));
  for (Message& message : encoded.messages) {
    scene_messages_.push_back(std::make_shared<const Message>(std::move(message)));
  }
  if (options.stop_on_signals) {
    signals_.add(SIGTERM);
    signals_.add(SIGINT);
    signals_.async_wait([this](boost::system::error_code error, int signal) {
      if (error) return;
      const std::string name = signal == SIGTERM ? "SIGTERM" : "SIGINT";
      stop("stopped by " + name, signal);
    });
  }
  accept_next();
  network_thread_ = boost::thread([this] { io_.run(); });
}

void RenderServer::Impl::stop(const std::string& why, int signal) {
  {
    boost::lock_guard<boost::mutex> lock(mutex_);
    if (stopped_) return;
    stopped_.emplace(why, signal);
    changed_.notify_all();
  }
  log_.line(why + "; telling " + std::to_string(clients().size()) + " client(s) QUIT");
  asio::post(io_, [this, why] { quit_all(why); });
}

void RenderServer::Impl::throw_if_stopped() const {
  if (stopped_) throw *stopped_;
}

void RenderServer::Impl::quit_all(const std::string& why) {
  boost::system::error_code ignored;
  acceptor_.close(ignored);
  signals_.cancel(ignored);
  std::vector<std::shared_ptr<Connection>> connections;
  {
    boost::lock_guard<boost::mutex> lock(mutex_);
    quitting_ = true;
    for (auto& [id, peer] : peers_) connections.push_back(peer.connection);
  }
  for (auto& connection : connections) connection->quit(why);
}

RenderServer::Impl::~Impl() {
  asio::post(io_, [this] { quit_all("server shutting down"); });
  {
    // Give clients a moment to receive QUIT; a client that does not read
    // must not keep the server from exiting.
    boost::unique_lock<boost::mutex> lock(mutex_);
    changed_.wait_for(lock, boost::chrono::seconds(2), [this] { return peers_.empty(); });
  }
  work_.reset();
  io_.stop();
  network_thread_.join();
}

void RenderServer::Impl::accept_next() {
  acceptor_.async_accept([this](boost::system::error_code error, tcp::socket socket) {
    if (error) {
      if (error != asio::error::operation_aborted) {
        log_.line("accept failed: " + error.message());
        accept_next();
      }
      return;
    }
    auto connection = std::make_shared<Connection>(*this, std::move(socket), next_connection_id_++);
    std::string refusal;
    {
      boost::lock_guard<boost::mutex> lock(mutex_);
      const auto failures = failures_.find(connection->address());
      if (options_.max_failures > 0 && failures != failures_.end() &&
          failures->second >= options_.max_failures) {
        refusal = "blocklisted after " + std::to_string(failures->second) + " failures";
      } else if (peers_.size() >= options_.max_connections) {
        refusal = "too many connections (limit " + std::to_string(options_.max_connections) + ")";
      } else {
        peers_[connection->id()] = Peer{connection, connection->peer(), false};
      }
    }
    if (refusal.empty()) {
      connection->start();
    } else {
      connection->refuse(refusal);
    }
    accept_next();
  });
}

std::vector<ClientStatus> RenderServer::Impl::clients() const {
  boost::lock_guard<boost::mutex> lock(mutex_);
  std::vector<ClientStatus> out;
  for (const auto& [id, peer] : peers_) {
    out.push_back({id, peer.address, peer.ready, peer.blocks,
                   peer.blocks
                       ? std::chrono::duration<double>(Clock::now() - peer.last_block).count()
                       : -1.0});
  }
  return out;
}

std::vector<uint64_t> RenderServer::Impl::ready_clients() const {
  std::vector<uint64_t> ready;
  for (const auto& [id, peer] : peers_) {
    if (peer.ready) ready.push_back(id);
  }
  return ready;
}

bool RenderServer::Impl::wait_for_ready_clients(size_t count, std::chrono::milliseconds timeout) {
  boost::unique_lock<boost::mutex> lock(mutex_);
  const bool ready = changed_.wait_for(lock, boost::chrono::milliseconds(timeout.count()),
                                       [&] { return stopped_ || ready_clients().size() >= count; });
  throw_if_stopped();
  return ready;
}

// Turns the scheduler's decisions into messages, in its order.
void RenderServer::Impl::send_all(const std::vector<Send>& sends) {
  const BlockScheduler& schedule = frame_->schedule;
  for (const Send& send : sends) {
    switch (send.what) {
      case Send::What::kRender: {
        protocol::RenderJob job = schedule.job();
        if (!frame_->started) {
          frame_->started = Clock::now();
          if (schedule.timed()) {
            arm_overdue(schedule.frame(),
                        BlockScheduler::kOverdueFactor * schedule.params().time_limit);
          }
        }
        if (schedule.timed()) {
          // A client that joins late has what is left of the limit; past it,
          // a sliver, in which it still takes every block's first sample.
          job.params.time_limit = std::max(job.params.time_limit - frame_->elapsed(), 1e-3);
        }
        send_to(send.client, std::make_shared<const Message>(protocol::make_render(job)));
        break;
      }
      case Send::What::kMinima:
        if (!frame_->minima) {
          frame_->minima =
              std::make_shared<const Message>(protocol::make_minima(*schedule.minima()));
        }
        send_to(send.client, frame_->minima);
        break;
      case Send::What::kAssign:
        send_to(send.client, std::make_shared<const Message>(
                                 protocol::make_assign({schedule.frame(), send.blocks})));
        break;
      case Send::What::kCancel:
        send_to(send.client, std::make_shared<const Message>(
                                 protocol::make_cancel({schedule.frame(), send.blocks})));
        break;
    }
  }
}

// A timer of its own per time-limited frame (started on any thread: nothing
// else touches it); when it fires, the frame, if it is still this one, backs
// up what is still owed (BlockScheduler::overdue).
void RenderServer::Impl::arm_overdue(uint32_t frame, double seconds) {
  auto timer = std::make_shared<asio::steady_timer>(
      io_, std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)));
  timer->async_wait([this, timer, frame, seconds](boost::system::error_code error) {
    if (error) return;
    boost::lock_guard<boost::mutex> lock(mutex_);
    if (!frame_ || frame_->schedule.frame() != frame || frame_->schedule.complete()) return;
    std::vector<uint64_t> owing, done;
    for (uint64_t client : ready_clients()) {
      (frame_->schedule.held_by(client).empty() ? done : owing).push_back(client);
    }
    const std::vector<uint64_t> slow =
        slow_deliverers(frame_->delivered, owing, done, Clock::now());
    const std::vector<Send> sends = frame_->schedule.overdue(slow);
    if (frame_->schedule.overdue_blocks() == 0) return;
    char text[200];
    std::snprintf(text, sizeof text,
                  "frame %u: %u block(s) still owed by %zu slow client(s) %.2f s in (%.1fx its "
                  "time limit); backed up at the clients that owe none",
                  frame, frame_->schedule.overdue_blocks(), slow.size(), seconds,
                  BlockScheduler::kOverdueFactor);
    log_.line(text);
    send_all(sends);
  });
}

void RenderServer::Impl::send_to(uint64_t connection_id, MessagePtr message) {
  asio::post(io_, [connection = peers_.at(connection_id).connection, message] {
    connection->send(message);
  });
}

// Checks a PILOT or BLOCK against the frame in progress: nullptr for a late
// message of an earlier frame (harmless, dropped), an error for one never asked.
RenderServer::Impl::Frame* RenderServer::Impl::frame_for(const Message& message) {
  const uint32_t frame_id = protocol::frame_number(message);
  if (frame_ && frame_id == frame_->schedule.frame()) return &*frame_;
  if (frame_id != 0 && frame_id <= last_frame_id_) return nullptr;  // frames count from 1
  throw ProtocolError(Code::kBadSequence, std::string(protocol::word(message.code)) +
                                              " for frame " + std::to_string(frame_id) +
                                              ", which was never asked for");
}

void RenderServer::Impl::on_pilot(Connection& connection, const Message& message) {
  boost::lock_guard<boost::mutex> lock(mutex_);
  Frame* frame = frame_for(message);
  if (frame == nullptr) return;
  if (!frame->schedule.wants_pilots()) {
    throw ProtocolError(Code::kBadSequence, "PILOT for a frame whose method needs none");
  }
  const protocol::PilotResult pilot = protocol::parse_pilot(message, frame->schedule.grid());
  const auto [receipt, sends] =
      frame->schedule.pilot_received(connection.id(), pilot.block, pilot.metric);
  if (receipt == Receipt::kNotOwned) throw_not_owned("PILOT", pilot.block);
  send_all(sends);
}

uint32_t RenderServer::Impl::begin_frame(const RenderParams& params, BlockCallback on_block) {
  boost::lock_guard<boost::mutex> lock(mutex_);
  throw_if_stopped();
  // Replaces a frame in progress: its late blocks are dropped.
  Frame& frame = frame_.emplace(++last_frame_id_, params, std::move(on_block));
  const std::vector<uint64_t> ready = ready_clients();
  if (ready.empty()) log_.line("no client is ready; the frame starts when one is");
  send_all(frame.schedule.start(ready));
  return frame.schedule.frame();
}

std::optional<FrameImage> RenderServer::Impl::wait_frame(uint32_t id,
                                                         std::chrono::milliseconds timeout) {
  boost::unique_lock<boost::mutex> lock(mutex_);
  const bool done = changed_.wait_for(lock, boost::chrono::milliseconds(timeout.count()), [&] {
    return stopped_ || !frame_ || frame_->schedule.frame() != id || frame_->schedule.complete();
  });
  throw_if_stopped();
  if (!done || !frame_ || frame_->schedule.frame() != id) return std::nullopt;
  FrameImage image = std::move(frame_->image);
  frame_.reset();
  return image;
}

FrameImage RenderServer::Impl::render_frame(const RenderParams& params, BlockCallback on_block) {
  const uint32_t id = begin_frame(params, std::move(on_block));
  while (true) {
    if (auto image = wait_frame(id, std::chrono::hours(1))) return std::move(*image);
  }
}

void RenderServer::Impl::on_ready(Connection& connection) {
  boost::lock_guard<boost::mutex> lock(mutex_);
  peers_.at(connection.id()).ready = true;
  if (frame_) send_all(frame_->schedule.client_ready(connection.id(), frame_->elapsed()));
  changed_.notify_all();
}

void RenderServer::Impl::on_block(Connection& connection, const Message& message) {
  boost::lock_guard<boost::mutex> lock(mutex_);
  Frame* frame = frame_for(message);
  if (frame == nullptr) return;  // the camera moved on
  protocol::BlockResult result = protocol::parse_block(message, frame->schedule.grid());
  const auto [receipt, sends] =
      frame->schedule.block_received(connection.id(), result.block, frame->elapsed());
  if (receipt == Receipt::kNotOwned) throw_not_owned("BLOCK", result.block);
  if (receipt == Receipt::kRepeat) return;  // another client's copy came first
  send_all(sends);
  const Block block = frame->schedule.grid().block(result.block);
  frame->image.set_block(block, BlockRadiance{std::move(result.rgb), std::move(result.samples),
                                              std::move(result.variance)});
  Peer& peer = peers_.at(connection.id());
  ++peer.blocks;
  peer.last_block = Clock::now();
  if (frame->schedule.timed()) {  // only an overdue time-limited frame asks (arm_overdue)
    Delivery& delivery = frame->delivered[connection.id()];
    if (delivery.bytes == 0) delivery.first = peer.last_block;
    delivery.bytes += message.payload.size();
    delivery.last = peer.last_block;
  }
  if (frame->on_block) frame->on_block(block, frame->image);
  if (frame->schedule.complete()) changed_.notify_all();
}

void RenderServer::Impl::on_lost(Connection& connection) {
  boost::lock_guard<boost::mutex> lock(mutex_);
  peers_.erase(connection.id());
  if (frame_ && !quitting_) {  // clients leaving after QUIT hand nothing over
    BlockScheduler& schedule = frame_->schedule;
    const std::vector<uint32_t> unfinished = schedule.held_by(connection.id());
    const std::vector<Send> sends = schedule.client_lost(connection.id());
    if (!unfinished.empty()) {
      std::string where;
      for (const Send& send : sends) {
        if (send.what != Send::What::kAssign) continue;
        where += (where.empty() ? "" : ", ") + block_list_text(send.blocks) + " to " +
                 peers_.at(send.client).address;
      }
      if (where.empty()) where = schedule.stranded() ? "none: no client is left" : "the queue";
      log_.line(connection.peer() + " was lost with block(s) " + block_list_text(unfinished) +
                " of frame " + std::to_string(schedule.frame()) + " unfinished; they go to " +
                where);
    }
    send_all(sends);
    if (schedule.stranded()) {
      log_.line("no client left for this frame's blocks; waiting for one to connect");
    }
  }
  changed_.notify_all();
}

RenderServer::RenderServer(const Scene& scene, const ServerOptions& options, std::ostream& log)
    : impl_(std::make_unique<Impl>(scene, options, log)) {}
RenderServer::~RenderServer() = default;
uint16_t RenderServer::port() const {
  return impl_->port();
}
std::vector<ClientStatus> RenderServer::clients() const {
  return impl_->clients();
}
void RenderServer::stop(const std::string& why) {
  impl_->stop(why, 0);
}
bool RenderServer::wait_for_ready_clients(size_t count, std::chrono::milliseconds timeout) {
  return impl_->wait_for_ready_clients(count, timeout);
}
uint32_t RenderServer::begin_frame(const RenderParams& params, BlockCallback on_block) {
  return impl_->begin_frame(params, std::move(on_block));
}
std::optional<FrameImage> RenderServer::wait_frame(uint32_t id, std::chrono::milliseconds timeout) {
  return impl_->wait_frame(id, timeout);
}
FrameImage RenderServer::render_frame(const RenderParams& params, BlockCallback on_block) {
  return impl_->render_frame(params, std::move(on_block));
}

}  // namespace dtracer
