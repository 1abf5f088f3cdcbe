#include "server/farm/link.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#ifdef __linux__
#include <linux/sockios.h>
#endif

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace dtracer {

std::optional<double> silent_too_long(bool owes, std::chrono::steady_clock::time_point last_read,
                                      std::chrono::steady_clock::time_point last_progress,
                                      std::chrono::steady_clock::time_point now, double timeout) {
  if (!owes) return std::nullopt;
  const double silent =
      std::chrono::duration<double>(now - std::max(last_read, last_progress)).count();
  if (silent > timeout) return silent;
  return std::nullopt;
}

std::vector<uint64_t> slow_deliverers(const std::map<uint64_t, Delivery>& delivered,
                                      const std::vector<uint64_t>& owing,
                                      const std::vector<uint64_t>& done,
                                      std::chrono::steady_clock::time_point now) {
  const auto rate = [&](uint64_t client, bool finished) {
    const auto found = delivered.find(client);
    if (found == delivered.end() || found->second.bytes == 0) return 0.0;
    const Delivery& d = found->second;
    const double span = std::chrono::duration<double>((finished ? d.last : now) - d.first).count();
    return double(d.bytes) / std::max(span, kRateWindow);
  };
  double fastest = 0.0;
  for (uint64_t client : done) fastest = std::max(fastest, rate(client, true));
  std::vector<uint64_t> slow;
  if (done.empty()) return slow;
  for (uint64_t client : owing) {
    const double r = rate(client, false);
    if (r == 0.0 || r < fastest / 4) slow.push_back(client);
  }
  return slow;
}

std::string utc_timestamp(std::chrono::system_clock::time_point time) {
  const auto milliseconds =
      std::chrono::floor<std::chrono::milliseconds>(time).time_since_epoch().count();
  const auto seconds = std::chrono::floor<std::chrono::seconds>(time);
  const std::time_t t = std::chrono::system_clock::to_time_t(seconds);
  std::tm utc{};
  ::gmtime_r(&t, &utc);
  char text[40];
  const size_t n = std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &utc);
  std::snprintf(text + n, sizeof text - n, ".%03dZ",
                static_cast<int>(milliseconds - seconds.time_since_epoch().count() * 1000));
  return text;
}

std::optional<size_t> unacknowledged_bytes(int socket) {
#ifdef SIOCOUTQ
  int bytes = 0;
  if (::ioctl(socket, SIOCOUTQ, &bytes) == 0 && bytes >= 0) return static_cast<size_t>(bytes);
#else
  (void)socket;
#endif
  return std::nullopt;
}


}  // namespace dtracer
