#include "client/net/render_client.h"

#include <poll.h>

#include <array>
#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <optional>

#include "client/session/client_session.h"
#include "core/protocol/protocol.h"
#include "core/util/asio.h"

namespace dtracer {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using protocol::Code;
using protocol::Message;

// Message I/O over one socket: blocking reads, reads with a deadline, and a
// non-blocking look at what has arrived. The parser bounds what is buffered.
class ServerLink {
 public:
  ServerLink(asio::io_context& io, const ClientOptions& options) : socket_(io) {
    tcp::resolver resolver(io);
    asio::connect(socket_, resolver.resolve(options.host, std::to_string(options.port)));
    socket_.set_option(tcp::no_delay(true));
  }

  Message read() { return *read_until(Clock::time_point::max()); }

  // nullopt if nothing complete arrived by `deadline`.
  std::optional<Message> read_until(Clock::time_point deadline) {
    while (true) {
      take_parsed();
      if (!inbox_.empty()) {
        Message message = std::move(inbox_.front());
        inbox_.pop_front();
        return message;
      }
      if (!wait_readable(deadline)) return std::nullopt;
      receive_some();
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

  void write(const Message& message) {
    const std::string header = protocol::format_header(message);
    const std::array<asio::const_buffer, 2> buffers = {asio::buffer(header),
                                                       asio::buffer(message.payload)};
    asio::write(socket_, buffers);
  }

 private:
  void take_parsed() {
    while (std::optional<Message> message = parser_.next()) inbox_.push_back(std::move(*message));
  }

  bool wait_readable(Clock::time_point deadline) {
    if (deadline == Clock::time_point::max()) return true;  // read_some blocks
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    pollfd fd{socket_.native_handle(), POLLIN, 0};
    return ::poll(&fd, 1, static_cast<int>(std::min<int64_t>(left.count(), 1 << 30))) > 0;
  }

  void receive_some() {
    boost::system::error_code error;
    const size_t n = socket_.read_some(asio::buffer(buffer_), error);
    if (error == asio::error::eof) throw std::runtime_error("the server closed the connection");
    if (error) throw boost::system::system_error(error, "reading from the server");
    parser_.feed(std::string_view(buffer_.data(), n));
  }

  tcp::socket socket_;
  protocol::MessageParser parser_;
  std::deque<Message> inbox_;  // parsed, not yet handled
  std::array<char, 1 << 16> buffer_;
};

// The socket around a ClientSession: every message goes to the session,
// RENDER starts a frame that is stepped here, between steps taking in what
// arrived for it and dropping it when a newer frame or QUIT is waiting.
class SocketClient {
 public:
  explicit SocketClient(ServerLink& link) : link_(link), session_(device_) {}

  // Returns false when the server said QUIT.
  bool handle(const Message& message) {
    if (message.code == Code::kQuit) return false;
    if (message.code == Code::kRender) {
      render(protocol::parse_render(message));
      return true;
    }
    if (std::optional<Message> reply = session_.handle(message)) link_.write(*reply);
    return true;
  }

 private:
  void render(const protocol::RenderJob& job) {
    const RenderParams& p = job.params;
    const Clock::time_point deadline =
        p.time_limit > 0 ? Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(p.time_limit))
                         : Clock::time_point::max();
    FrameSink sink = message_sink([this](const Message& m) {
      link_.write(m);
      if (m.code == Code::kBlock) last_sent_ = Clock::now();
    });
    FrameHooks hooks;
    hooks.between_packets = [this, frame = job.frame] { keep_alive(frame); };
    hooks.out_of_time = [deadline] { return Clock::now() >= deadline; };
    FrameRun run = session_.start(job, std::move(sink), std::move(hooks));
    auto wanted = [&run](const Message& m) { return run.wants(m); };
    while (true) {
      const FrameRun::Status status = run.step();
      if (status == FrameRun::Status::kFinished) break;
      if (link_.superseded(job.frame)) return;  // QUIT, or the camera moved on
      while (auto m = link_.take_if(wanted)) run.take(*m);
      if (run.awaiting_minima()) {
        // Every block waits for the frame's minima: nothing to do but wait.
        std::optional<Message> m = link_.read_until(deadline);
        if (!m) break;
        if (!run.wants(*m)) {
          const std::string got(protocol::word(m->code));
          link_.unread(std::move(*m));
          if (link_.superseded(job.frame)) return;
          throw protocol::ProtocolError(Code::kBadSequence, "waiting for MINIMA, got " + got);
        }
        run.take(*m);
      }
    }
    run.finish();
  }

  // Between packets: tells the server we are alive if we have been quiet a
  // while (its --client-timeout drops clients that owe work and say nothing).
  void keep_alive(uint32_t frame) {
    const Clock::time_point now = Clock::now();
    if (now - last_sent_ < kHeartbeatInterval) return;
    link_.write(protocol::make_alive(frame));
    last_sent_ = now;
  }

  static constexpr std::chrono::milliseconds kHeartbeatInterval{200};

  ServerLink& link_;
  EmbreeDevice device_;
  ClientSession session_;
  Clock::time_point last_sent_ = Clock::now();
};

}  // namespace

int run_client(const ClientOptions& options, std::ostream& log) {
  const std::string server = options.host + ":" + std::to_string(options.port);
  asio::io_context io;
  std::optional<ServerLink> link;
  try {
    link.emplace(io, options);
    link->write(protocol::make_hello(options.token));
    const Message reply = link->read();
    if (protocol::is_error(reply.code)) {
      log << "dtracer_client: " << server << " refused us: " << protocol::free_text(reply) << "\n";
      return 1;
    }
    protocol::expect_ok(reply);
    SocketClient session(*link);
    while (session.handle(link->read())) {
    }
    return 0;
  } catch (const protocol::ProtocolError& error) {
    log << "dtracer_client: " << server << " sent bad input: " << error.what() << "\n";
    try {
      if (link) link->write(protocol::make_error(error));
    } catch (const std::exception&) {
      // The server may already be gone; the error above is what matters.
    }
  } catch (const std::exception& error) {
    log << "dtracer_client: " << server << ": " << error.what() << "\n";
    try {  // tell the server, as the protocol asks, unless it is what went away
      if (link) link->write(protocol::make_error(Code::kError, error.what()));
    } catch (const std::exception&) {
    }
  }
  return 1;
}

}  // namespace dtracer
