// dtracer_stub_clients HOST PORT N: N clients that speak the protocol up to
// INIT as dtracer_client does (HELLO, OK to SCENE and to every scene message,
// OK to INIT) but neither decode the scene nor build a BVH, so that one
// machine can stand in for a farm of N: what they measure is the shipping.
// They parse only the line grammar, which versions 1 to 3 share, so the
// same stubs measure any of those servers (--version; the scene shipping of
// 2 and 3 is the same). Prints when the first, the
// median and the last of them had INIT, counted from when all started.
#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

struct Options {
  std::string host;
  std::string port;
  int clients = 1;
  int version = 3;
  double timeout = 60;
};

struct Outcome {
  double ready_seconds = -1;  // -1: not ready within the timeout
  uint64_t bytes = 0;
  std::string problem;
};

int connect_to(const Options& o) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(o.host.c_str(), o.port.c_str(), &hints, &found) != 0) return -1;
  int fd = -1;
  for (addrinfo* a = found; a != nullptr && fd < 0; a = a->ai_next) {
    fd = socket(a->ai_family, a->ai_socktype, a->ai_protocol);
    if (fd >= 0 && connect(fd, a->ai_addr, a->ai_addrlen) != 0) {
      close(fd);
      fd = -1;
    }
  }
  freeaddrinfo(found);
  return fd;
}

bool send_text(int fd, const std::string& text) {
  return send(fd, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size());
}

// Scene messages and MINIMA carry a payload of <LGT> bytes, the line's last token.
bool has_payload(int code) {
  return (code >= 200 && code <= 209) || code == 211 || code == 301 || code == 400;
}

Outcome run_one(const Options& o, Clock::time_point start) {
  Outcome out;
  const int fd = connect_to(o);
  if (fd < 0) {
    out.problem = "cannot connect";
    return out;
  }
  timeval slice{0, 200000};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &slice, sizeof slice);
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  send_text(fd, "100 HELLO " + std::to_string(o.version) + "\n");
  const Clock::time_point deadline =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.timeout));
  std::string line;
  uint64_t skip = 0;  // payload bytes still to come
  std::vector<char> buffer(1 << 16);
  while (Clock::now() < deadline) {
    const ssize_t n = recv(fd, buffer.data(), buffer.size(), 0);
    if (n == 0) {
      out.problem = "the server closed the connection";
      break;
    }
    if (n < 0) continue;  // the timeout slice
    out.bytes += static_cast<uint64_t>(n);
    for (ssize_t i = 0; i < n; ++i) {
      if (skip > 0) {
        const uint64_t take = std::min<uint64_t>(skip, static_cast<uint64_t>(n - i));
        skip -= take;
        i += static_cast<ssize_t>(take) - 1;
        continue;
      }
      if (buffer[i] != '\n') {
        line += buffer[i];
        continue;
      }
      if (!line.empty() && line.back() == '\r') line.pop_back();
      const int code =
          line.size() >= 3 && line[0] != 'O' ? std::atoi(line.substr(0, 3).c_str()) : 0;
      if (has_payload(code)) skip = std::strtoull(line.c_str() + line.rfind(' ') + 1, nullptr, 10);
      if (code >= 500) {
        out.problem = "the server said: " + line;
        close(fd);
        return out;
      }
      const bool answer = code == 212 || (code >= 200 && code <= 211);
      line.clear();
      if (answer) send_text(fd, "OK\n");
      if (code == 210) {
        out.ready_seconds = std::chrono::duration<double>(Clock::now() - start).count();
        close(fd);
        return out;
      }
    }
  }
  if (out.problem.empty()) out.problem = "not ready within the timeout";
  close(fd);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--version" && i + 1 < argc) {
      o.version = std::atoi(argv[++i]);
    } else if (a == "--timeout" && i + 1 < argc) {
      o.timeout = std::atof(argv[++i]);
    } else {
      positional.push_back(a);
    }
  }
  if (positional.size() != 3) {
    std::fprintf(stderr,
                 "usage: dtracer_stub_clients HOST PORT N [--version 1|2|3] [--timeout SECONDS]\n");
    return 2;
  }
  o.host = positional[0];
  o.port = positional[1];
  o.clients = std::max(1, std::atoi(positional[2].c_str()));
  std::vector<Outcome> outcomes(o.clients);
  std::vector<std::thread> threads;
  const Clock::time_point start = Clock::now();
  for (int i = 0; i < o.clients; ++i)
    threads.emplace_back([&, i] { outcomes[i] = run_one(o, start); });
  for (std::thread& t : threads) t.join();
  std::vector<double> ready;
  uint64_t bytes = 0;
  for (const Outcome& out : outcomes) {
    bytes += out.bytes;
    if (out.ready_seconds >= 0) ready.push_back(out.ready_seconds);
  }
  std::sort(ready.begin(), ready.end());
  for (const Outcome& out : outcomes)
    if (!out.problem.empty()) {
      std::fprintf(stderr, "dtracer_stub_clients: %s\n", out.problem.c_str());
      break;
    }
  if (ready.empty()) {
    std::printf("ready 0/%d received %llu\n", o.clients, static_cast<unsigned long long>(bytes));
    return 1;
  }
  std::printf("ready %zu/%d first %.3f median %.3f last %.3f received %llu\n", ready.size(),
              o.clients, ready.front(), ready[ready.size() / 2], ready.back(),
              static_cast<unsigned long long>(bytes));
  return ready.size() == static_cast<size_t>(o.clients) ? 0 : 1;
}
