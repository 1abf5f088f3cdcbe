// One frame's block scheduling, apart from the network: which client renders
// which ranks (b mod N, or a work queue of one-block ranks), where a lost
// client's ranks go, which BLOCK and PILOT lines are accepted, when MINIMA
// can be sent and when the frame is complete. It opens no socket, takes no
// lock and reads no clock: RenderServer feeds it the frame's events and sends
// what it returns, so that every decision can be tested without a farm.
//
// Clients are named by their connection id. The caller checks that a message
// is of this frame (frame()) and parses it against grid() before passing it on.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <ostream>
#include <set>
#include <span>
#include <vector>

#include "core/frame/block_grid.h"
#include "core/frame/render_params.h"
#include "core/protocol/protocol.h"

namespace dtracer {

// --balance: mod gives each ready client one rank of b mod N; dynamic makes
// every block a rank and hands them out as clients finish (a work queue).
enum class Balance : uint8_t { kMod, kDynamic };

class BlockScheduler {
 public:
  // A message the caller sends to one client: RENDER of job(rank), or MINIMA
  // of minima(). Sends are returned in the order they must go out.
  struct Send {
    enum class What : uint8_t { kRender, kMinima };
    What what = What::kRender;
    uint64_t client = 0;
    uint32_t rank = 0;  // kRender only
    bool operator==(const Send&) const = default;
  };
  // What became of a BLOCK or PILOT line.
  enum class Receipt : uint8_t {
    kAccepted,  // new: the caller uses it
    kRepeat,    // already in (a reassigned rank renders it again): dropped
    kNotOwned,  // not among the sender's ranks: a protocol error
  };

  // `params` as asked; params() is what the clients are told (effective_pilot).
  BlockScheduler(uint32_t frame, const RenderParams& params, Balance balance);

  uint32_t frame() const { return frame_; }
  const RenderParams& params() const { return params_; }
  const BlockGrid& grid() const { return grid_; }
  // The work queue applies to fixed sampling without a time limit only: adaptive
  // minima wait for every block's pilot, and time-limited rounds hold all of a
  // client's blocks until the end. Otherwise the frame goes by b mod N.
  bool dynamic() const { return dynamic_; }
  // snr and contrast (thesis eq. 4.4): every block's PILOT before MINIMA.
  bool wants_pilots() const { return !pilot_metrics_.empty(); }
  // Every block's minimum spp, once every block's pilot is in.
  const std::optional<protocol::Minima>& minima() const { return minima_; }
  // The RENDER line of a rank of this frame.
  protocol::RenderJob job(uint32_t rank) const;
  bool complete() const { return remaining_ == 0; }
  // Ranks of a lost client that nobody was left to take: the next ready client takes them.
  bool has_orphans() const { return !orphan_ranks_.empty(); }

  // The clients ready when the frame begins, in id order. With none, the frame
  // waits for the first client_ready.
  std::vector<Send> start(std::span<const uint64_t> ready_clients);
  // A client that has the scene (and its INIT) now.
  std::vector<Send> client_ready(uint64_t client);
  // A client's connection closed: its ranks go to the ready clients left.
  std::vector<Send> client_lost(uint64_t client);
  // DONE of this frame: under the work queue the client takes the next rank.
  std::vector<Send> done_received(uint64_t client);
  // A BLOCK of this frame, its index checked against grid().
  Receipt block_received(uint64_t client, uint32_t block);
  // A PILOT of this frame; the last one missing makes MINIMA go to every
  // client that holds a rank. Of a frame that wants none, no pilot is owned.
  struct PilotReceipt {
    Receipt receipt = Receipt::kAccepted;
    std::vector<Send> sends;
  };
  PilotReceipt pilot_received(uint64_t client, uint32_t block, double metric);

 private:
  void dispatch(std::vector<Send>& sends);
  void hand_out_next(uint64_t client, std::vector<Send>& sends);
  void assign_rank(uint64_t client, uint32_t rank, std::vector<Send>& sends);
  bool owns(uint64_t client, uint32_t block) const;

  uint32_t frame_;
  RenderParams params_;
  BlockGrid grid_;
  bool dynamic_;
  std::set<uint64_t> ready_;   // clients that may take ranks
  bool dispatched_ = false;    // N and the first ranks fixed
  uint32_t client_count_ = 1;  // N of b mod N
  uint32_t next_rank_ = 0;     // dynamic: the next rank nobody has
  // Client -> the ranks it renders; a client holds none until it takes one.
  std::map<uint64_t, std::set<uint32_t>> ranks_of_;
  // Lost with their client while nobody was left to take them.
  std::vector<uint32_t> orphan_ranks_;
  std::vector<uint8_t> received_;  // per block
  uint32_t remaining_;             // blocks not yet received
  // Adaptive snr/contrast: per block, NaN until it comes; empty for other methods.
  std::vector<double> pilot_metrics_;
  uint32_t pilots_missing_ = 0;
  std::optional<protocol::Minima> minima_;
};

std::ostream& operator<<(std::ostream& out, const BlockScheduler::Send& send);  // test failures

}  // namespace dtracer
