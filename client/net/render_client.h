// The compute client: single-threaded and synchronous. It says HELLO,
// receives the scene, builds its Embree scene on INIT, renders the blocks of
// its rank for every RENDER, and sends each block back as it finishes.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

namespace dtracer {

struct ClientOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  std::string token;
};

// Runs until the server says QUIT (returns 0) or the connection fails, the
// server goes away or sends garbage (returns 1 after one clear line on `log`).
int run_client(const ClientOptions& options, std::ostream& log);

}  // namespace dtracer
