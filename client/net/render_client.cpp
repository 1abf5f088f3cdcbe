#include "client/net/render_client.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <deque>
#include <functional>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>
#include <system_error>
#include <thread>

#include "client/net/outgoing_batch.h"
#include "client/session/client_session.h"
#include "core/protocol/protocol.h"
#include "core/util/asio.h"
#include "core/util/keepalive.h"

namespace dtracer {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using protocol::Code;
using protocol::Message;

// Thrown where the client may leave once options.stop is set: between
// packets, while it waits, and after a write under way (ServerLink::send).
struct StopRequested {};

// What a client leaving writes (its last results, an ERROR) waits at most
// this long for the server to take it, and its goodbye as long for the
// server to close.
constexpr std::chrono::seconds kLastWords{1};

std::string seconds_text(double seconds) {
  std::ostringstream text;
  text << seconds << " s";
  return text.str();
}

// Message I/O over one socket: blocking reads, reads with a deadline, a
// non-blocking look at what has arrived, and writes that a stop request
// interrupts. The socket is non-blocking; every wait is a poll() in short
// slices. The parser bounds what is buffered.
class ServerLink {
 public:
  ServerLink(asio::io_context& io, const ClientOptions& options) : options_(options), socket_(io) {
    tcp::resolver resolver(io);
    const auto endpoints = resolver.resolve(options.host, std::to_string(options.port));
    // Asynchronous so that a stop request is seen while a connect to a host
    // that does not answer waits for the kernel to give up (minutes).
    boost::system::error_code connected = asio::error::would_block;
    asio::async_connect(
        socket_, endpoints,
        [&connected](boost::system::error_code error, const tcp::endpoint&) { connected = error; });
    while (connected == asio::error::would_block) {
      if (options.stop != nullptr && *options.stop) throw StopRequested{};
      io.run_for(std::chrono::milliseconds(100));
    }
    if (connected) throw boost::system::system_error(connected, "connect");
    socket_.set_option(tcp::no_delay(true));
    socket_.non_blocking(true);
    set_keepalive(socket_.native_handle(), options.keepalive);
  }

  // The next message. `promised` names what the server owes us now; nullptr:
  // nothing, it may be idle for ever (a user at the display between frames).
  Message read(const char* promised) { return *read_until(Clock::time_point::max(), promised); }

  // nullopt if nothing complete arrived by `deadline`. While something is
  // promised, or part of a message has arrived, a silence longer than the
  // read timeout throws, naming the wait: the server is hung or gone.
  std::optional<Message> read_until(Clock::time_point deadline, const char* promised) {
    Clock::time_point heard = Clock::now();
    while (true) {
      take_parsed();
      if (!inbox_.empty()) {
        Message message = std::move(inbox_.front());
        inbox_.pop_front();
        return message;
      }
      const bool partial = parser_.buffered() > 0;
      Clock::time_point until = deadline;
      bool timed = false;
      if ((partial || promised != nullptr) && options_.read_timeout > 0) {
        const Clock::time_point limit =
            heard + std::chrono::duration_cast<Clock::duration>(
                        std::chrono::duration<double>(options_.read_timeout));
        timed = limit <= deadline;
        until = std::min(limit, deadline);
      }
      if (!wait_readable(until)) {
        if (!timed) return std::nullopt;
        const std::string what = partial ? "the rest of a message (" +
                                               std::to_string(parser_.buffered()) +
                                               " bytes of it so far)"
                                         : std::string(promised);
        throw std::runtime_error("the server said nothing for " +
                                 seconds_text(options_.read_timeout) + " while waiting for " +
                                 what + " (--read-timeout)");
      }
      receive_some();
      heard = Clock::now();
    }
  }

  // Takes in whatever has arrived, without waiting.
  void poll() {
    boost::system::error_code error;
    while (socket_.available(error) > 0 && !error) receive_some();
    take_parsed();
  }

  // Removes and returns the first waiting message that `match` accepts.
  std::optional<Message> take_if(const std::function<bool(const Message&)>& match) {
    for (auto it = inbox_.begin(); it != inbox_.end(); ++it) {
      if (!match(*it)) continue;
      Message message = std::move(*it);
      inbox_.erase(it);
      return message;
    }
    return std::nullopt;
  }

  // Ends our side first (a FIN), then reads and drops what the server still
  // sends until it closes, for at most `bound`: closing with bytes unread
  // would reset the connection, and the server would see an error instead
  // of a goodbye.
  void close_gracefully(std::chrono::milliseconds bound) {
    boost::system::error_code error;
    socket_.shutdown(tcp::socket::shutdown_send, error);
    const Clock::time_point deadline = Clock::now() + bound;
    while (!error && Clock::now() < deadline) {
      pollfd fd{socket_.native_handle(), POLLIN, 0};
      if (::poll(&fd, 1, 50) > 0) socket_.read_some(asio::buffer(buffer_), error);  // EOF ends it
      if (error == asio::error::would_block) error = {};
    }
  }

  // Puts a message back to be read first.
  void unread(Message message) { inbox_.push_front(std::move(message)); }

  // A waiting message ends frame `frame`: a newer frame's RENDER, or QUIT.
  bool superseded(uint32_t frame) {
    poll();
    for (const Message& m : inbox_) {
      if (m.code == Code::kQuit) return true;
      if (m.code == Code::kRender && protocol::parse_render(m).frame > frame) return true;
    }
    return false;
  }

  // Writes `message` now, after any results still waiting in the batch.
  void write(Message message) {
    batch_.add(std::move(message), Clock::now());
    flush();
  }

  // As write(), on the way out (an ERROR after a failure): it gives up at
  // `deadline` and is deaf to a stop request.
  void write_before(Message message, Clock::time_point deadline) {
    batch_.add(std::move(message), Clock::now());
    flush_before(deadline);
  }

  // A result (BLOCK, PILOT): it leaves with the batch, when that is due.
  void send_soon(Message message) {
    const Clock::time_point now = Clock::now();
    batch_.add(std::move(message), now);
    flush_if_due(now);
  }

  void flush_if_due(Clock::time_point now) {
    if (batch_.due(now)) flush();
  }

  // The batch in one gather write; a stop request shortens its wait (send()).
  void flush() { flush(Clock::time_point::max(), true); }

  // As flush(), on the way out: the results finished before a stop still
  // count, but a server that takes nothing must not hold a client that was
  // asked to stop.
  void flush_before(Clock::time_point deadline) { flush(deadline, false); }

  Clock::time_point last_write() const { return last_write_; }

 private:
  void flush(Clock::time_point deadline, bool stoppable) {
    if (batch_.empty()) return;
    const std::vector<Message> messages = batch_.take();
    std::vector<std::string> headers;
    std::vector<asio::const_buffer> buffers;
    headers.reserve(messages.size());
    buffers.reserve(2 * messages.size());
    for (const Message& message : messages) {
      headers.push_back(protocol::format_header(message));
      buffers.push_back(asio::buffer(headers.back()));
      buffers.push_back(asio::buffer(message.payload));
    }
    send(std::move(buffers), deadline, stoppable);
    last_write_ = Clock::now();
  }

  // Writes all of `buffers`, waiting for room as reads wait for data. A
  // server that stops reading (hung, or stopped by SIGSTOP) fills the
  // window, and a blocking write would hold the client, deaf to SIGTERM,
  // until TCP_USER_TIMEOUT or for ever (the server's kernel answers the
  // window probes). A stop request that comes while a `stoppable` write
  // waits gives it what a leaving client's last words get (kLastWords),
  // then the stop goes on: on a slow link the blocks still arrive. A write
  // still unfinished at its deadline is cut short: the link writes nothing
  // more, and the server takes half a message and the close as the end of
  // the connection, as it takes a client's crash; the blocks it had not
  // received go to other clients.
  void send(std::vector<asio::const_buffer> buffers, Clock::time_point deadline, bool stoppable) {
    if (cut_) throw std::runtime_error("a write to the server was cut short before");
    bool started = false, stopping = false;
    while (true) {
      boost::system::error_code error;
      size_t written = socket_.write_some(buffers, error);
      started = started || written > 0;
      if (error && error != asio::error::would_block) {
        cut_ = started;
        throw boost::system::system_error(error, "writing to the server");
      }
      auto first = buffers.begin();
      for (; first != buffers.end() && written >= first->size(); ++first) written -= first->size();
      buffers.erase(buffers.begin(), first);
      if (buffers.empty()) break;
      buffers.front() += written;
      if (!error) continue;  // a partial write: there may be room for more at once
      if (stoppable && !stopping && options_.stop != nullptr && *options_.stop) {
        stopping = true;
        deadline = std::min(deadline, Clock::now() + kLastWords);
      }
      if (!wait_writable(deadline)) {
        cut_ = started;
        if (stopping) throw StopRequested{};
        throw std::runtime_error("the server took nothing of a write in time");
      }
    }
    if (stopping) throw StopRequested{};
  }

  // False once `deadline` has passed; true when there may be room (or an
  // error, which the next write_some reports), or a slice of 100 ms has gone.
  bool wait_writable(Clock::time_point deadline) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    pollfd fd{socket_.native_handle(), POLLOUT, 0};
    if (::poll(&fd, 1, static_cast<int>(std::min<int64_t>(left.count(), 100))) < 0 &&
        errno != EINTR)
      throw std::system_error(errno, std::generic_category(), "waiting to write to the server");
    return true;
  }

  void take_parsed() {
    while (std::optional<Message> message = parser_.next()) inbox_.push_back(std::move(*message));
  }

  // Waits in short slices so that a stop request (a signal) is seen soon even
  // when poll() is not interrupted by it.
  bool wait_readable(Clock::time_point deadline) {
    while (true) {
      if (options_.stop != nullptr && *options_.stop) throw StopRequested{};
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return false;
      pollfd fd{socket_.native_handle(), POLLIN, 0};
      const int ready = ::poll(&fd, 1, static_cast<int>(std::min<int64_t>(left.count(), 100)));
      if (ready > 0) return true;
      if (ready < 0 && errno != EINTR) {
        throw std::system_error(errno, std::generic_category(), "waiting for the server");
      }
    }
  }

  void receive_some() {
    boost::system::error_code error;
    const size_t n = socket_.read_some(asio::buffer(buffer_), error);
    if (error == asio::error::would_block) return;  // poll() woke us for nothing
    if (error == asio::error::eof) throw std::runtime_error("the server closed the connection");
    if (error == asio::error::timed_out) {
      throw std::runtime_error("the server's host stopped answering (TCP keepalive, " +
                               seconds_text(options_.keepalive) + " idle)");
    }
    if (error) throw boost::system::system_error(error, "reading from the server");
    parser_.feed(std::string_view(buffer_.data(), n));
  }

  const ClientOptions& options_;
  tcp::socket socket_;
  protocol::MessageParser parser_;
  std::deque<Message> inbox_;  // parsed, not yet handled
  std::array<char, 1 << 16> buffer_;
  OutgoingBatch batch_;  // results not yet written
  Clock::time_point last_write_ = Clock::now();
  bool cut_ = false;  // a write ended part-way: the stream is no longer whole
};

// The socket around a ClientSession: every message goes to the session,
// RENDER makes the frame's run, which renders here between messages, taking
// in what arrived for it (ASSIGN, CANCEL, MINIMA) and stopping when a newer
// frame or QUIT is waiting.
class SocketClient {
 public:
  SocketClient(ServerLink& link, const std::atomic<bool>* stop, const EmbreeDevice& device,
               SceneStore& store)
      : link_(link), stop_(stop), session_(device, DecodeLimits{}, &store) {}

  // Until QUIT.
  void serve() {
    while (true) {
      const std::optional<Message> message = link_.read_until(wake_at(), promised());
      if (message && !handle(*message)) return;
      work();
      link_.flush();  // before waiting: nothing finished stays behind
    }
  }

 private:
  // What the server owes us now: the rest of the scene until INIT, MINIMA
  // while everything we hold waits for it; otherwise nothing (idle is allowed).
  const char* promised() const {
    if (!session_.has_scene()) return "the scene";
    return awaiting_minima() ? "MINIMA after PILOT" : nullptr;
  }

  bool awaiting_minima() const {
    return run_ && run_->status() == FrameRun::Status::kAwaitingMinima;
  }

  // A frame waiting for MINIMA under a time limit sends what it has at the
  // limit, MINIMA or not.
  Clock::time_point wake_at() const {
    return awaiting_minima() ? deadline_ : Clock::time_point::max();
  }

  // Returns false when the server said QUIT.
  bool handle(const Message& message) {
    if (message.code == Code::kQuit) return false;
    if (message.code == Code::kRender) {
      begin(protocol::parse_render(message));
    } else if (run_ && run_->wants(message)) {
      run_->take(message);
    } else {
      if (message.code == Code::kInit) run_.reset();  // it renders from the scene INIT replaces
      if (std::optional<Message> reply = session_.handle(message)) link_.write(*reply);
    }
    return true;
  }

  void begin(const protocol::RenderJob& job) {
    const RenderParams& p = job.params;
    deadline_ = p.time_limit > 0 ? Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                      std::chrono::duration<double>(p.time_limit))
                                 : Clock::time_point::max();
    FrameSink sink = message_sink([this](Message m) {
      if (m.code == Code::kBlock || m.code == Code::kPilot) return link_.send_soon(std::move(m));
      link_.write(std::move(m));
    });
    FrameHooks hooks;
    hooks.between_packets = [this, frame = job.frame] {
      check_stop();
      keep_alive(frame);
    };
    hooks.seconds_left = [this] {
      return std::chrono::duration<double>(deadline_ - Clock::now()).count();
    };
    run_.reset();  // a newer frame: the camera moved on
    run_.emplace(session_.start(job, std::move(sink), std::move(hooks)));
  }

  // Renders while the frame has work, taking in what arrives for it between
  // steps; returns when nothing is left to do now (idle, or waiting for
  // MINIMA), or when a newer frame or QUIT is waiting.
  void work() {
    if (!run_) return;
    const auto wanted = [this](const Message& m) { return run_->wants(m); };
    while (true) {
      check_stop();
      if (link_.superseded(run_->frame())) return;
      while (std::optional<Message> m = link_.take_if(wanted)) run_->take(*m);
      if (run_->step() != FrameRun::Status::kWorking) return;
    }
  }

  // A packet boundary: the blocks sent so far are whole, the frame's others
  // go to the remaining clients once the server sees us leave.
  void check_stop() const {
    if (stop_ != nullptr && *stop_) throw StopRequested{};
  }

  // Between packets: sends the results that have waited long enough, and
  // tells the server we are alive if we have been quiet a while (its
  // --client-timeout drops clients that owe work and say nothing).
  void keep_alive(uint32_t frame) {
    // The clock every 32nd packet: read at each, it was 1.2 % of a Whitted
    // animation's CPU, and 32 packets take a few milliseconds at most.
    if (++packets_unclocked_ < kPacketsPerClockRead) return;
    packets_unclocked_ = 0;
    const Clock::time_point now = Clock::now();
    link_.flush_if_due(now);
    if (now - link_.last_write() < kHeartbeatInterval) return;
    link_.write(protocol::make_alive(frame));
  }

  static constexpr std::chrono::milliseconds kHeartbeatInterval{200};
  static constexpr uint32_t kPacketsPerClockRead = 32;

  ServerLink& link_;
  const std::atomic<bool>* stop_;
  ClientSession session_;
  std::optional<FrameRun> run_;  // the last RENDER's frame, until a newer one
  Clock::time_point deadline_ = Clock::time_point::max();  // its time limit
  uint32_t packets_unclocked_ = 0;
};

enum class Ending { kQuit, kStopped, kRefused, kFailed };

// What outlives a connection: the Embree device and the scenes held.
struct ClientState {
  EmbreeDevice device;
  SceneStore store;
};

// One connection, from connect to QUIT or failure. Resets `backoff` once the
// server accepted our HELLO.
Ending run_session(const ClientOptions& options, std::ostream& log, Backoff& backoff,
                   ClientState& state) {
  const std::string server = options.host + ":" + std::to_string(options.port);
  asio::io_context io;
  std::optional<ServerLink> link;
  try {
    link.emplace(io, options);
    link->write(protocol::make_hello(options.token));
    const Message reply = link->read("the reply to HELLO");
    if (protocol::is_error(reply.code)) {
      log << "dtracer_client: " << server << " refused us: " << protocol::free_text(reply) << "\n";
      return reply.code == Code::kBadVersion || reply.code == Code::kBadAuth ? Ending::kRefused
                                                                             : Ending::kFailed;
    }
    protocol::expect_ok(reply);
    backoff.reset();
    SocketClient(*link, options.stop, state.device, state.store).serve();
    return Ending::kQuit;
  } catch (const StopRequested&) {
    // Closing is the goodbye.
    log << "dtracer_client: " << server << ": asked to stop; closing the connection\n";
    if (link) {
      try {
        link->flush_before(Clock::now() + kLastWords);  // the finished blocks still count
      } catch (const std::exception&) {
      }
      link->close_gracefully(kLastWords);
    }
    return Ending::kStopped;
  } catch (const protocol::ProtocolError& error) {
    log << "dtracer_client: " << server << " sent bad input: " << error.what() << "\n";
    try {
      if (link) link->write_before(protocol::make_error(error), Clock::now() + kLastWords);
    } catch (const std::exception&) {
      // The server may already be gone; the error above is what matters.
    }
  } catch (const std::exception& error) {
    log << "dtracer_client: " << server << ": " << error.what() << "\n";
    try {  // tell the server, as the protocol asks, unless it is what went away
      if (link) {
        link->write_before(protocol::make_error(Code::kError, error.what()),
                           Clock::now() + kLastWords);
      }
    } catch (const std::exception&) {
    }
  }
  return Ending::kFailed;
}

// False if a stop was asked for while sleeping.
bool sleep_unless_stopped(Backoff::Duration delay, const std::atomic<bool>* stop) {
  const Clock::time_point until = Clock::now() + std::chrono::duration_cast<Clock::duration>(delay);
  while (Clock::now() < until) {
    if (stop != nullptr && *stop) return false;
    std::this_thread::sleep_for(
        std::min<Clock::duration>(until - Clock::now(), std::chrono::milliseconds(50)));
  }
  return stop == nullptr || !*stop;
}

}  // namespace

Backoff::Backoff(uint64_t seed, Duration initial, Duration cap, double jitter)
    : initial_(initial), cap_(cap), jitter_(jitter), random_(seed) {}

Backoff::Duration Backoff::next() {
  const double base =
      std::min(cap_.count(), initial_.count() * std::ldexp(1.0, std::min(attempts_, 30u)));
  ++attempts_;
  return Duration(base * (1.0 + jitter_ * std::uniform_real_distribution<double>(0, 1)(random_)));
}

void set_keepalive(int fd, double idle_seconds) {
  if (idle_seconds <= 0) return;
  const Keepalive keepalive = keepalive_after(static_cast<int>(std::lround(idle_seconds)));
  configure_keepalive(fd, keepalive);  // best effort, as before: the session works without it
  // A busy client whose blocks go unacknowledged gets no keepalive probes:
  // TCP_USER_TIMEOUT gives up on unacknowledged data in the same time.
  const unsigned user_timeout =
      static_cast<unsigned>(keepalive.idle + keepalive.interval * keepalive.count) * 1000u;
  setsockopt(fd, IPPROTO_TCP, TCP_USER_TIMEOUT, &user_timeout, sizeof user_timeout);
}

int run_client(const ClientOptions& options, std::ostream& log) {
  const std::string server = options.host + ":" + std::to_string(options.port);
  Backoff backoff(options.retry_seed);
  ClientState state{
      {},
      SceneStore(options.scene_cache, options.scene_cache_bytes,
                 [&log](const std::string& text) { log << "dtracer_client: " << text << "\n"; })};
  while (true) {
    const Ending ending = run_session(options, log, backoff, state);
    if (ending == Ending::kQuit || ending == Ending::kStopped) return 0;
    if (ending == Ending::kRefused || !options.retry) return 1;
    const Backoff::Duration delay = backoff.next();
    log << "dtracer_client: " << server << ": retrying in " << std::fixed << std::setprecision(2)
        << delay.count() << " s\n"
        << std::defaultfloat;
    if (!sleep_unless_stopped(delay, options.stop)) {
      log << "dtracer_client: asked to stop; not retrying\n";
      return 0;
    }
  }
}

}  // namespace dtracer
