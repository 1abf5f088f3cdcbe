// The compute client: single-threaded and synchronous. It says HELLO,
// receives the scene (or names the one it holds), builds its Embree scene on
// INIT, renders the blocks each ASSIGN of a RENDER's frame names, and sends
// the blocks back as they finish, a few at a time (outgoing_batch.h).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <ostream>
#include <random>
#include <string>

namespace dtracer {

struct ClientOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  std::string token;
  // TCP keepalive: probes after this many idle seconds, then every half of it
  // (at least 1 s), 3 unanswered probes end the connection; 0 = off. This is
  // what notices a server host that vanished while the client sits idle.
  double keepalive = 10.0;
  // Seconds the server may stay silent while the client waits for something
  // it was promised (the rest of a message, the reply to HELLO, the scene
  // until INIT, MINIMA after PILOT); 0 = no limit. Idle between frames the
  // server may be silent for ever (a user at the display).
  double read_timeout = 30.0;
  // Waits for the server and reconnects with backoff after a failed connect
  // or a lost connection, until QUIT (or a refused HELLO, or `stop`).
  bool retry = false;
  uint64_t retry_seed = 0;  // seeds the backoff's jitter
  // Scenes by id: the last one stays in memory across reconnects; with a
  // directory, each scene received is also kept there (at most
  // scene_cache_bytes in all, least recently used removed first), so that a
  // restarted client need not receive it again either.
  std::string scene_cache;
  uint64_t scene_cache_bytes = uint64_t{1} << 30;
  // Set (e.g. by a signal handler) to leave at the next packet boundary (a
  // write under way gets a second to finish, then is cut short: the server
  // takes that as the connection's end): the connection closed, run_client
  // returns 0.
  const std::atomic<bool>* stop = nullptr;
};

// The delays between reconnection attempts: `initial`, doubling up to `cap`,
// each with up to `jitter` (a fraction) added from a seeded source so that a
// farm's clients do not all knock at once, and so tests can replay it.
class Backoff {
 public:
  using Duration = std::chrono::duration<double>;
  explicit Backoff(uint64_t seed = 0, Duration initial = Duration(0.5),
                   Duration cap = Duration(10.0), double jitter = 0.1);
  // The delay before the next attempt; each call doubles the next (to the cap).
  Duration next();
  // After a successful session: the next failure starts from `initial` again.
  void reset() { attempts_ = 0; }

 private:
  Duration initial_, cap_;
  double jitter_;
  uint32_t attempts_ = 0;
  std::mt19937_64 random_;
};

// Sets SO_KEEPALIVE with TCP_KEEPIDLE = `idle_seconds`, TCP_KEEPINTVL = half
// of it (at least 1 s) and TCP_KEEPCNT = 3 on socket `fd`; 0 leaves it off.
void set_keepalive(int fd, double idle_seconds);

// Runs until the server says QUIT (returns 0) or the connection fails, the
// server goes away or sends garbage (returns 1 after one clear line on `log`).
// With `retry`, only QUIT, a refused HELLO (1) or `stop` end it. `stop` returns 0.
int run_client(const ClientOptions& options, std::ostream& log);

}  // namespace dtracer
