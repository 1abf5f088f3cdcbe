// The display server's network side: Boost.Asio on one network thread, one
// Connection object per client, one write in flight per connection. The
// frame being rendered is shared state under a lock; callers on other
// threads (headless main, GUI) ask for frames and wait for them.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "core/frame_image.h"
#include "core/protocol.h"
#include "core/render_params.h"
#include "core/scene.h"

namespace dtracer {

struct ServerOptions {
  std::string listen_address = "127.0.0.1";  // loopback unless told otherwise
  uint16_t port = 0;                         // 0: an ephemeral port
  std::string token;                         // required in HELLO when non-empty
  protocol::Limits limits;
  RenderParams init;                         // image and block size announced by INIT
};

struct ClientStatus {
  uint64_t id = 0;
  std::string peer;
  bool ready = false;  // has the scene and its INIT
};

class RenderServer {
 public:
  RenderServer(const Scene& scene, const ServerOptions& options, std::ostream& log);
  ~RenderServer();  // tells every client QUIT, then stops the network thread
  RenderServer(const RenderServer&) = delete;
  RenderServer& operator=(const RenderServer&) = delete;

  uint16_t port() const;
  std::vector<ClientStatus> clients() const;

  // Blocks until at least `count` clients hold the scene or `timeout` passes;
  // says which.
  bool wait_for_ready_clients(size_t count, std::chrono::milliseconds timeout);

  // Renders one frame on the clients that are ready (waiting for one if none
  // is); blocks of a client lost mid-frame go to the others. `on_block` (may
  // be empty) is called on the network thread as each new block lands.
  FrameImage render_frame(const RenderParams& params,
                          const std::function<void(const Block&)>& on_block = {});

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dtracer
