// dtracer_client HOST PORT: a single-threaded compute client.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdlib>
#include <iostream>
#include <streambuf>
#include <string>

#include "client/net/render_client.h"
#include "core/util/cpu_features.h"

namespace {

// Set by SIGTERM/SIGINT; the client leaves at the next packet boundary (a
// write under way gets a second to finish).
std::atomic<bool> stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

void on_stop_signal(int) {
  stop_requested = true;
}

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  // SA_RESTART: a system call the signal interrupts goes on; the client's
  // waits, for data and for room to write, poll in short slices and see the
  // flag.
  action.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

// Standard error, one write(2) per line: the clients of one node share one
// stream (dtracer-client-node, the journal), and std::cerr's piecewise writes
// interleave there mid-line.
class LineWriter : public std::streambuf {
 public:
  ~LineWriter() override { sync(); }

 protected:
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    line_.push_back(traits_type::to_char_type(c));
    if (line_.back() == '\n') sync();
    return c;
  }
  int sync() override {
    for (size_t done = 0; done < line_.size();) {
      const ssize_t n = ::write(STDERR_FILENO, line_.data() + done, line_.size() - done);
      if (n <= 0) break;  // nowhere to report it
      done += static_cast<size_t>(n);
    }
    line_.clear();
    return 0;
  }

 private:
  std::string line_;
};

// The CPU check and the choice of the kernel's width, before every other
// static initializer (glibc passes constructors the program's arguments).
__attribute__((constructor(101))) void check_the_cpu_and_pick_the_kernel(int, char** argv, char**) {
  dtracer::run_the_widest_kernel(dtracer::kBuiltKernel, "dtracer_client", argv);
}

}  // namespace

int main(int argc, char** argv) {
  dtracer::ClientOptions options;
  CLI::App app{
      "dtracer compute client: connects to a dtracer_server, receives the scene and renders "
      "the image blocks the server assigns it until the server says QUIT.\n"
      "Usage: dtracer_client HOST PORT [--token T] [--retry] [--keepalive S] "
      "[--read-timeout S] [--scene-cache DIR] [--scene-cache-size MB]\n"
      "Scenes are named by content (SHA-256): the last one stays in memory across "
      "reconnects, and with --scene-cache each scene received is kept in DIR too, so a "
      "reconnect, a server restart or a client restart with the same scene ships only its "
      "id.\n"
      "The server may be silent for ever between frames (a user at the display); TCP "
      "keepalive notices a host that vanished. The read timeout applies only while the "
      "client waits for something it was promised: the rest of a message, the reply to "
      "HELLO, the scene until INIT, MINIMA after PILOT.\n"
      "SIGTERM/SIGINT: stops at the next packet boundary, closes the connection, exits 0.\n"
      "Exit status: 0 after QUIT or a stop signal, 1 on any failure (with --retry: only "
      "when the server refuses the HELLO, 504/505)."};
  app.footer(std::string("Render kernel: ") +
             (dtracer::kBuiltKernel == dtracer::KernelTarget::kAvx512
                  ? "sixteen lanes, AVX-512 (dtracer_client_avx512)."
                  : "eight lanes, AVX2 (dtracer_client).") +
             " On a CPU with AVX-512, dtracer_client runs dtracer_client_avx512 from beside it "
             "(faster, the same pixels); DTRACER_KERNEL=avx2 keeps the eight-lane kernel, "
             "DTRACER_KERNEL=avx512 insists on the sixteen-lane one.");
  app.add_option("host", options.host, "server address")->required();
  app.add_option("port", options.port, "server port")->required()->check(CLI::Range(1, 65535));
  app.add_option("--token", options.token, "shared token (default: $DTRACER_TOKEN)");
  app.add_flag("--retry", options.retry,
               "wait for the server, and reconnect after a failed connect or a lost "
               "connection (backoff 0.5 s doubling to 10 s, +10% jitter) until QUIT");
  app.add_option("--keepalive", options.keepalive,
                 "TCP keepalive: probe after SECONDS idle, then every SECONDS/2, give up after "
                 "3 probes (also bounds unacknowledged sends); 0 = off")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--read-timeout", options.read_timeout,
                 "SECONDS the server may be silent while it owes the client something "
                 "(see above); 0 = no limit")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--scene-cache", options.scene_cache,
                 "DIR: keep the scenes received there (one file per scene id, verified on use; "
                 "the clients of a machine may share it)");
  double cache_megabytes = double(options.scene_cache_bytes >> 20);
  app.add_option("--scene-cache-size", cache_megabytes,
                 "MB the scene cache may hold; the least recently used scenes go first")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e9));
  CLI11_PARSE(app, argc, argv);
  options.scene_cache_bytes = static_cast<uint64_t>(cache_megabytes * (1 << 20));
  if (options.token.empty()) {
    if (const char* token = std::getenv("DTRACER_TOKEN")) options.token = token;
  }
  options.retry_seed = static_cast<uint64_t>(getpid());  // farm nodes spread their retries
  install_stop_handlers();
  options.stop = &stop_requested;
  LineWriter lines;
  std::ostream log(&lines);
  return dtracer::run_client(options, log);
}
