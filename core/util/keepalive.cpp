#include "core/util/keepalive.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace dtracer {

Keepalive keepalive_after(int seconds) {
  return Keepalive{std::max(1, seconds), std::max(1, seconds / 2), 3};
}

std::string configure_keepalive(int socket, const Keepalive& keepalive) {
  const int on = 1;
  auto set = [socket](int level, int name, int value, const char* what) -> std::string {
    if (::setsockopt(socket, level, name, &value, sizeof value) == 0) return {};
    return std::string(what) + ": " + std::strerror(errno);
  };
  std::string error = set(SOL_SOCKET, SO_KEEPALIVE, on, "SO_KEEPALIVE");
#ifdef TCP_KEEPIDLE
  if (error.empty()) error = set(IPPROTO_TCP, TCP_KEEPIDLE, keepalive.idle, "TCP_KEEPIDLE");
  if (error.empty()) error = set(IPPROTO_TCP, TCP_KEEPINTVL, keepalive.interval, "TCP_KEEPINTVL");
  if (error.empty()) error = set(IPPROTO_TCP, TCP_KEEPCNT, keepalive.count, "TCP_KEEPCNT");
#endif
  return error;
}

}  // namespace dtracer
