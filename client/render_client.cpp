#include "client/render_client.h"

#include <array>
#include <deque>
#include <memory>
#include <optional>

#include <utility>  // Boost 1.74 asio/awaitable.hpp uses std::exchange without it

#include <boost/asio.hpp>

#include "core/protocol.h"
#include "core/render.h"
#include "core/scene_codec.h"
#include "core/trace_scene.h"

namespace dtracer {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using protocol::Code;
using protocol::Message;

// Blocking message I/O over one socket; the parser bounds what is buffered.
class ServerLink {
 public:
  ServerLink(asio::io_context& io, const ClientOptions& options) : socket_(io) {
    tcp::resolver resolver(io);
    asio::connect(socket_, resolver.resolve(options.host, std::to_string(options.port)));
    socket_.set_option(tcp::no_delay(true));
  }

  Message read() {
    while (true) {
      if (!inbox_.empty()) {
        Message message = std::move(inbox_.front());
        inbox_.pop_front();
        return message;
      }
      if (std::optional<Message> message = parser_.next()) return std::move(*message);
      boost::system::error_code error;
      const size_t n = socket_.read_some(asio::buffer(buffer_), error);
      if (error == asio::error::eof) throw std::runtime_error("the server closed the connection");
      if (error) throw boost::system::system_error(error, "reading from the server");
      parser_.feed(std::string_view(buffer_.data(), n));
    }
  }

  // Takes in whatever has arrived without waiting; true if a message in it
  // ends the frame being rendered (a newer frame's RENDER, or QUIT).
  bool superseded(uint32_t frame) {
    boost::system::error_code error;
    while (socket_.available(error) > 0 && !error) {
      const size_t n = socket_.read_some(asio::buffer(buffer_), error);
      if (error) break;
      parser_.feed(std::string_view(buffer_.data(), n));
    }
    while (std::optional<Message> message = parser_.next()) inbox_.push_back(std::move(*message));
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
    const BlockGrid grid = protocol::block_grid(job.params);
    for (uint32_t b = job.rank; b < grid.block_count(); b += job.client_count) {
      BlockRadiance pixels = render_block(*scene_, *trace_, grid.block(b), job.params);
      protocol::BlockResult result{job.frame, b, std::move(pixels.rgb), std::move(pixels.samples)};
      link_.write(protocol::make_block(result));
      // The camera may have moved on: a newer frame makes this one moot.
      if (link_.superseded(job.frame)) return;
    }
    link_.write(protocol::make_done(job.frame));
  }

  ServerLink& link_;
  EmbreeDevice device_;
  std::optional<SceneDecoder> decoder_{std::in_place};
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<TraceScene> trace_;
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
  }
  return 1;
}

}  // namespace dtracer
