// The client's results on their way out: finished blocks (and pilots) wait
// here to leave together, so that a frame of many small blocks is a few
// large writes instead of one system call and one wakeup of the server per
// block. A 640x480 Whitted frame at 1 spp is 300 blocks of 32x32, 0.2 ms of
// rendering and 12 KiB each: written one by one, the system calls and the
// context switches they caused cost more than the bytes.
//
// The batch is due once it holds kFullBytes, or once its oldest message has
// waited kMaxWait: the client looks at each result it adds and every 32nd
// camera packet, so a slow block holds a finished one back a little past
// kMaxWait at most. Whatever else is written (DONE, ALIVE, a reply) takes
// the batch along first, in order.
#pragma once

#include <chrono>
#include <cstddef>
#include <utility>
#include <vector>

#include "core/protocol/protocol.h"

namespace dtracer {

class OutgoingBatch {
 public:
  using Clock = std::chrono::steady_clock;
  // Past this the server's 64 KiB reads gain nothing from waiting longer.
  static constexpr size_t kFullBytes = size_t{64} << 10;
  // Under a frame time of a display refresh, and short beside a block.
  static constexpr Clock::duration kMaxWait = std::chrono::milliseconds(2);

  void add(protocol::Message message, Clock::time_point now) {
    if (messages_.empty()) oldest_ = now;
    bytes_ += message.payload.size();
    messages_.push_back(std::move(message));
  }

  bool due(Clock::time_point now) const {
    return !messages_.empty() && (bytes_ >= kFullBytes || now - oldest_ >= kMaxWait);
  }

  bool empty() const { return messages_.empty(); }

  // The held messages, oldest first; the batch is empty after, whatever
  // becomes of them (a write that fails half-way is not tried again).
  std::vector<protocol::Message> take() {
    bytes_ = 0;
    return std::exchange(messages_, {});
  }

 private:
  std::vector<protocol::Message> messages_;
  size_t bytes_ = 0;  // of the payloads: a header line is a few dozen bytes
  Clock::time_point oldest_{};
};

}  // namespace dtracer
