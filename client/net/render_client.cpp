#include "client/net/render_client.h"

#include <poll.h>

#include <array>
#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <optional>

#include "core/render/adaptive_render.h"
#include "core/util/asio.h"
#include "core/protocol/protocol.h"
#include "core/render/render.h"
#include "core/protocol/scene_codec.h"
#include "core/render/trace_scene.h"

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

// What the client holds between messages: the scene being received, then
// the scene and its Embree structures once INIT has come.
class ClientSession {
 public:
  explicit ClientSession(ServerLink& link) : link_(link) {}

  // Returns false when the server said QUIT.
  bool handle(const Message& message) {
    switch (message.code) {
      case Code::kInit:
        init(message);
        return true;
      case Code::kRender:
        render(protocol::parse_render(message));
        return true;
      case Code::kMinima:
        return true;  // of a frame already finished or abandoned
      case Code::kQuit:
        return false;
      default:
        if (protocol::is_error(message.code)) {
          throw std::runtime_error("the server reported an error: " +
                                   std::string(protocol::free_text(message)));
        }
        // Scene messages; a new scene may follow INIT and replaces the old one at its INIT.
        decoder_->accept(message);
        link_.write(protocol::make_ok());
        return true;
    }
  }

 private:
  void init(const Message& message) {
    protocol::parse_init(message);  // validated; the sizes that count come with each RENDER
    scene_ = std::make_unique<Scene>(decoder_->finish());
    decoder_.emplace();
    trace_ = std::make_unique<TraceScene>(device_, *scene_);
    link_.write(protocol::make_ok());
  }

  void render(const protocol::RenderJob& job) {
    if (!trace_) {
      throw protocol::ProtocolError(Code::kBadSequence, "RENDER before the scene's INIT");
    }
    if (job.params.pilot == PilotMethod::kOff && job.params.time_limit == 0.0) {
      render_fixed(job);
    } else {
      render_in_rounds(job);
    }
  }

  // Fixed spp, no time limit: block after block, each sent as it finishes.
  void render_fixed(const protocol::RenderJob& job) {
    const BlockGrid grid = block_grid(job.params);
    const std::function<void()> heartbeat = [&] { keep_alive(job.frame); };
    for (uint32_t b = job.rank; b < grid.block_count(); b += job.client_count) {
      BlockRadiance pixels =
          render_block(*scene_, *trace_, grid.block(b), job.params, nullptr, heartbeat);
      send_block(job.frame, b, std::move(pixels));
      // The camera may have moved on: a newer frame makes this one moot.
      if (link_.superseded(job.frame)) return;
    }
    link_.write(protocol::make_done(job.frame));
  }

  // Adaptive or time-limited: rounds over all the client's blocks (pilot
  // first, then the frame's minima if the method needs them, then every
  // unconverged pixel). Ranks of a lost client (a RENDER of the same frame)
  // join on the way.
  void render_in_rounds(const protocol::RenderJob& job) {
    const RenderParams& p = job.params;
    const Clock::time_point deadline =
        p.time_limit > 0 ? Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(p.time_limit))
                         : Clock::time_point::max();
    const AdaptiveRenderer::OutOfTime out_of_time = [&, deadline] {
      keep_alive(job.frame);
      return Clock::now() >= deadline;
    };
    AdaptiveRenderer renderer(*scene_, *trace_, p);
    const BlockGrid grid = block_grid(p);
    uint32_t jobs = 0;  // RENDERs taken: each is answered by a DONE
    auto take = [&](const Message& m) {
      if (m.code == Code::kRender) {
        ++jobs;
        const uint32_t rank = protocol::parse_render(m).rank;
        for (uint32_t b = rank; b < grid.block_count(); b += job.client_count)
          renderer.add_block(b);
      }
      if (m.code == Code::kMinima) {
        renderer.set_minima(protocol::parse_minima(m, grid, p.spp).per_block);
      }
    };
    auto of_this_frame = [&](const Message& m) { return is_frame_message(m, job.frame); };
    take(protocol::make_render(job));
    while (!renderer.finished() && !out_of_time()) {
      const AdaptiveRenderer::RoundResult round = renderer.run_round(out_of_time);
      for (const auto& [b, metric] : round.piloted) {
        if (needs_block_minima(p.pilot)) link_.write(protocol::make_pilot({job.frame, b, metric}));
      }
      for (uint32_t b : round.completed) send_block(job.frame, b, renderer.result(b));
      if (link_.superseded(job.frame)) return;  // QUIT, or the camera moved on
      while (auto m = link_.take_if(of_this_frame)) take(*m);
      if (renderer.all_piloted() && !renderer.has_minima()) {
        // Every block waits for the frame's minima: nothing to do but wait.
        std::optional<Message> m = link_.read_until(deadline);
        if (!m) break;
        if (!of_this_frame(*m)) {
          const std::string got(protocol::word(m->code));
          link_.unread(std::move(*m));
          if (link_.superseded(job.frame)) return;
          throw protocol::ProtocolError(Code::kBadSequence, "waiting for MINIMA, got " + got);
        }
        take(*m);
      }
    }
    for (uint32_t b : renderer.unfinished_blocks()) send_block(job.frame, b, renderer.result(b));
    for (uint32_t i = 0; i < jobs; ++i) link_.write(protocol::make_done(job.frame));
  }

  static bool is_frame_message(const Message& m, uint32_t frame) {
    if (m.code == Code::kMinima) return !m.args.empty() && m.args[0] == std::to_string(frame);
    return m.code == Code::kRender && protocol::parse_render(m).frame == frame;
  }

  void send_block(uint32_t frame, uint32_t block, BlockRadiance pixels) {
    protocol::BlockResult result{frame, block, std::move(pixels.rgb), std::move(pixels.samples)};
    link_.write(protocol::make_block(result));
    last_sent_ = Clock::now();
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
  std::optional<SceneDecoder> decoder_{std::in_place};
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<TraceScene> trace_;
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
    ClientSession session(*link);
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
