// The display server's network side: Boost.Asio on one network thread, one
// Connection object per client, one write in flight per connection. The
// frame being rendered is shared state under a lock; callers on other
// threads (headless main, GUI) ask for frames and wait for them.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/frame/frame_image.h"
#include "core/frame/render_params.h"
#include "core/protocol/protocol.h"
#include "core/scene/scene.h"

namespace dtracer {

struct ServerOptions {
  std::string listen_address = "127.0.0.1";  // loopback unless told otherwise
  uint16_t port = 0;                         // 0: an ephemeral port
  std::string token;                         // required in HELLO when non-empty
  protocol::Limits limits;
  // Seconds a client owing an answer may stay silent; while our bytes still
  // move towards it, it is reading, not silent.
  double client_timeout = 30.0;
  // Seconds without traffic before TCP keepalive probes a client (every
  // keepalive/2 s, 3 probes), so a vanished host is noticed; 0 = off.
  int keepalive = 10;
  size_t max_connections = 256;  // more are turned away with 506 LIMIT
  uint32_t max_failures = 0;     // protocol failures before an address is refused; 0 = never
  RenderParams init;                         // image and block size announced by INIT
  // SIGTERM and SIGINT stop the server (stop()): headless runs, not the window.
  bool stop_on_signals = false;
};

// Thrown by the waits of a server that was stopped.
class ServerStopped : public std::runtime_error {
 public:
  ServerStopped(const std::string& why, int signal) : std::runtime_error(why), signal_(signal) {}
  int signal() const { return signal_; }  // the signal that stopped it, or 0

 private:
  int signal_;
};

// Throws "cannot listen on HOST:PORT: <reason>" unless `host` (a name or an
// address) resolves to an address that `port` can be bound on. The server
// binds again itself; this lets a command line fail before loading a scene.
void check_listen(const std::string& host, uint16_t port);

struct ClientStatus {
  uint64_t id = 0;
  std::string peer;
  bool ready = false;  // has the scene and its INIT
  uint64_t blocks = 0;               // blocks it delivered, all frames
  double seconds_since_block = -1.0;  // -1: none yet
};

class RenderServer {
 public:
  RenderServer(const Scene& scene, const ServerOptions& options, std::ostream& log);
  ~RenderServer();  // tells every client QUIT, then stops the network thread
  RenderServer(const RenderServer&) = delete;
  RenderServer& operator=(const RenderServer&) = delete;

  uint16_t port() const;
  std::vector<ClientStatus> clients() const;

  // Tells every client QUIT (`why`), takes no more, and makes the waits
  // below throw ServerStopped. Any thread.
  void stop(const std::string& why);

  // Blocks until at least `count` clients hold the scene or `timeout` passes;
  // says which. This and the frame calls below throw ServerStopped after stop().
  bool wait_for_ready_clients(size_t count, std::chrono::milliseconds timeout);

  // Called on the network thread, under the frame lock, as each new block
  // lands in the frame image: copy what you need and return quickly.
  using BlockCallback = std::function<void(const Block&, const FrameImage&)>;

  // Starts a frame on the clients that are ready (or on the first that gets
  // ready) and returns its id at once; clients that get ready later take
  // part at once (server/farm/block_scheduler.h). A frame in progress is
  // abandoned: its late blocks are dropped. The unfinished blocks of a client
  // lost mid-frame go to the others.
  uint32_t begin_frame(const RenderParams& params, BlockCallback on_block = {});
  // The finished frame `id`, or nullopt if it is not done within `timeout`
  // (or was replaced by a newer one).
  std::optional<FrameImage> wait_frame(uint32_t id, std::chrono::milliseconds timeout);
  // begin_frame + wait_frame until done.
  FrameImage render_frame(const RenderParams& params, BlockCallback on_block = {});

  class Impl;  // opaque; public so the connections in the .cpp can name it

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace dtracer
