// What the server decides about one client's TCP link, apart from Asio so
// that it can be tested without a farm: when a peer counts as silent, how
// far the kernel got with what we sent (keepalive: core/util/keepalive.h).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/util/keepalive.h"

namespace dtracer {

// A peer that owes an answer (the scene's OKs, INIT's OK, a frame's DONEs)
// is silent since the later of the last bytes read from it and the last
// bytes of ours its TCP stack took (a slow reader keeps taking them; one
// that stopped reading does not). A peer that owes nothing is never silent.
// Returns how long it has been silent, or nullopt when that is not beyond
// `timeout` seconds.
std::optional<double> silent_too_long(bool owes, std::chrono::steady_clock::time_point last_read,
                                      std::chrono::steady_clock::time_point last_progress,
                                      std::chrono::steady_clock::time_point now, double timeout);

// What one client delivered of a frame: BLOCK payload bytes, and when its
// first and last BLOCK came.
struct Delivery {
  uint64_t bytes = 0;
  std::chrono::steady_clock::time_point first{}, last{};
};

// Which of the clients that still owe a time-limited frame's blocks deliver
// too slowly to wait for: those that sent none, and those whose rate is
// under a quarter of the fastest client that owes nothing. A rate is bytes
// over the time from a client's first BLOCK to its last (to `now` while it
// still owes), counted as at least kRateWindow, so that a burst of a few
// blocks does not look fast beyond measure. With no client done, none is
// slow: there is nobody to back them up.
inline constexpr double kRateWindow = 0.1;  // seconds
std::vector<uint64_t> slow_deliverers(const std::map<uint64_t, Delivery>& delivered,
                                      const std::vector<uint64_t>& owing,
                                      const std::vector<uint64_t>& done,
                                      std::chrono::steady_clock::time_point now);

// The server log's time stamp: ISO 8601 UTC with milliseconds,
// 2026-12-17T17:40:43.123Z.
std::string utc_timestamp(std::chrono::system_clock::time_point time);

// Bytes we wrote on a TCP socket that the peer has not acknowledged yet
// (SIOCOUTQ): while it shrinks, the peer is reading. nullopt where the
// kernel does not say.
std::optional<size_t> unacknowledged_bytes(int socket);


}  // namespace dtracer
