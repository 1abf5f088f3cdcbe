// One frame's block scheduling, apart from the network: which client renders
// which blocks, where a lost client's unfinished blocks go, what a client
// that joins mid-frame takes, which BLOCK and PILOT lines are accepted, when
// MINIMA can be sent and when the frame is complete. It opens no socket,
// takes no lock and reads no clock: RenderServer feeds it the frame's events
// (and, for a client joining a time-limited frame, how far into the frame it
// is) and sends what it returns, so that every decision can be tested
// without a farm.
//
// Without a time limit the frame is a work queue. A ready client takes more
// blocks once it holds fewer than half of a refill it can work on (and
// fewer than kAhead at the least: one to render while the next is on its
// way), as many as it takes to hold a quarter of an even share of the
// blocks left, remaining / (4 x ready clients), between kAhead and
// kMostAhead: a frame of many cheap blocks (a 1-spp frame's 300 take 0.2 ms
// each) costs a few dozen ASSIGNs and DONEs, not one of each per block, and
// its last blocks still go out two at a time. Half a refill ahead, because
// results come back a few at a time (client/net/outgoing_batch.h): a client
// topped up only when it was down to one block ran dry while its finished
// ones and the next ASSIGN were on their way. A client that
// joins takes its blocks at once. Once the queue is empty, a client with
// room takes a backup copy of a block that one other client holds: the last
// one of the client with the most left (the block it would reach last), the
// one held longest among equals (a straggler's, whose results are slow to
// come). The first copy of a result to arrive is taken and the block is
// CANCELled at the others. A lost client's unfinished blocks go back to the front of the
// queue, so they go to whichever clients ask next; its received blocks stay.
// With snr and contrast the work before MINIMA is the pilots: a client keeps
// the blocks it piloted (their samples are there) and takes more to pilot,
// and afterwards the queue and the backups balance the rest. Per-block
// results do not depend on who renders a block or what else it holds, so
// the frame is the same bit for bit however the blocks went.
//
// Under a time limit every client samples all of its blocks until the limit,
// so that none is starved: the frame is dealt out whole at the start, in
// interleaved shares, and nothing is duplicated. A lost client's unfinished
// blocks are dealt out over all the others; a client that joins takes what
// nobody holds and, while more than half of the limit is left, its share of
// the others' blocks (CANCELled there; later, moving them would cost them
// more samples than it adds). So does a client whose whole share settled
// (every pixel stopped) while more than half of the limit is left: no client
// idles while another still has pixels to sample.
//
// A time-limited frame past kOverdueFactor times its limit (RenderServer
// says when, and which clients deliver too slowly: overdue()) backs up every
// block those slow clients still owe at the clients that owe nothing, and at
// each client that delivers its last block later: a block given after the
// limit comes back after its first round (one sample per pixel), so a client
// whose results crawl over a slow link cannot hold the frame back; the first
// copy in is taken, as with backups.
//
// Clients are named by their connection id. The caller checks that a message
// is of this frame (frame()) and parses it against grid() before passing it on.
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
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

class BlockScheduler {
 public:
  // A client of a queued frame with fewer blocks than this (or than half of
  // refill_target) to work on is sent more, up to refill_target; backups
  // go to it below this.
  static constexpr uint32_t kAhead = 2;
  // The most blocks a refill tops a client up to.
  static constexpr uint32_t kMostAhead = 16;
  // How late a time-limited frame may be before its owed blocks are backed
  // up: the bound a straggler may cost a frame (issue #16), 20 %.
  static constexpr double kOverdueFactor = 1.2;

  // A message the caller sends to one client: RENDER of job(), MINIMA of
  // minima(), ASSIGN or CANCEL of `blocks` (increasing). Sends are returned
  // in the order they must go out.
  struct Send {
    enum class What : uint8_t { kRender, kMinima, kAssign, kCancel };
    What what = What::kRender;
    uint64_t client = 0;
    std::vector<uint32_t> blocks;  // kAssign, kCancel
    bool operator==(const Send&) const = default;
  };
  using Sends = std::vector<Send>;
  // What became of a BLOCK or PILOT line.
  enum class Receipt : uint8_t {
    kAccepted,  // new: the caller uses it
    kRepeat,    // already in (another copy came first): dropped
    kNotOwned,  // never assigned to the sender: a protocol error
  };
  struct Outcome {
    Receipt receipt = Receipt::kAccepted;
    Sends sends;
  };

  // `params` as asked; params() is what the clients are told (effective_pilot).
  BlockScheduler(uint32_t frame, const RenderParams& params);

  uint32_t frame() const { return frame_; }
  const RenderParams& params() const { return params_; }
  const BlockGrid& grid() const { return grid_; }
  // The RENDER of this frame.
  protocol::RenderJob job() const { return {frame_, params_}; }
  // A time limit: dealt out whole; otherwise a work queue.
  bool timed() const { return params_.time_limit > 0.0; }
  // snr and contrast (thesis eq. 4.4): every block's PILOT before MINIMA.
  bool wants_pilots() const { return !pilot_metrics_.empty(); }
  // Every block's minimum spp, once every block's pilot is in.
  const std::optional<protocol::Minima>& minima() const { return minima_; }
  bool complete() const { return remaining_ == 0; }
  // Blocks wait with no client ready to take them.
  bool stranded() const { return ready_.empty() && !complete(); }
  // The blocks `client` holds (assigned, neither received nor cancelled), in
  // the order it renders them.
  std::vector<uint32_t> held_by(uint64_t client) const;

  // The clients ready when the frame begins. With none, the frame waits for
  // the first client_ready.
  Sends start(std::span<const uint64_t> ready_clients);
  // A client that has the scene (and its INIT) now, `elapsed` seconds after
  // the frame's first RENDER went out (only a time-limited frame asks).
  Sends client_ready(uint64_t client, double elapsed = 0.0);
  // A client's connection closed: its unfinished blocks go to the others.
  Sends client_lost(uint64_t client);
  // A BLOCK of this frame, its index checked against grid(), `elapsed`
  // seconds after the frame's first RENDER went out (only a time-limited
  // frame asks: a client whose whole share settled while more than half of
  // the limit is left takes a share of the others' blocks, as a joiner does;
  // unknown counts as late).
  Outcome block_received(uint64_t client, uint32_t block,
                         double elapsed = std::numeric_limits<double>::infinity());
  // A PILOT of this frame; the last one missing makes MINIMA go to every
  // client that holds blocks. Of a frame that wants none, no pilot is owned.
  Outcome pilot_received(uint64_t client, uint32_t block, double metric);
  // A time-limited frame is kOverdueFactor times its limit old: the blocks
  // still owed by the `slow` clients are dealt over the ready clients that
  // hold none, as backups. Nothing for a frame without a time limit.
  Sends overdue(std::span<const uint64_t> slow);
  // Blocks still owed by the slow clients when overdue() was called (0 before).
  uint32_t overdue_blocks() const { return overdue_blocks_; }

 private:
  // A client's held blocks are keyed (ASSIGN number, block): the order it
  // renders them, and how long ago each was given out.
  using HoldKey = uint64_t;
  static HoldKey hold_key(uint32_t assignment, uint32_t block) {
    return (uint64_t{assignment} << 32) | block;
  }
  struct BlockState {
    std::map<uint64_t, HoldKey> holders;  // client -> its key for the block
    bool received = false;
    bool queued = false;  // held by nobody and waiting in queue_
  };
  struct ClientState {
    bool rendered = false;             // was sent the RENDER
    bool has_minima = false;           // was sent MINIMA
    std::map<HoldKey, uint32_t> held;  // -> block
    uint32_t workable = 0;             // held blocks it can work on now
    std::vector<bool> ever;            // per block: was assigned it this frame
  };

  // Before MINIMA, a piloted block waits: only pilots are work.
  bool in_pilot_phase() const { return wants_pilots() && !minima_; }
  bool workable(uint32_t block) const;
  ClientState& client(uint64_t id);
  const ClientState* find_client(uint64_t id) const;
  void hold(uint64_t client, uint32_t block, uint32_t assignment);
  void release(uint64_t client, uint32_t block);
  void announce(uint64_t client, std::vector<uint32_t> blocks, Sends& sends);
  void assign(uint64_t client, std::vector<uint32_t> blocks, Sends& sends);
  void cancel_elsewhere(uint32_t block, uint64_t keeper, Sends& sends,
                        std::vector<uint64_t>& cancelled);
  uint32_t refill_target() const;
  void refill(uint64_t client, Sends& sends);
  std::optional<uint32_t> next_queued();
  std::vector<uint32_t> take_queue();
  std::optional<uint32_t> backup_for(uint64_t thief) const;
  void deal(const std::vector<uint32_t>& blocks, Sends& sends,
            std::optional<std::vector<uint64_t>> takers = std::nullopt);
  void take_share(uint64_t joiner, Sends& sends);
  bool owned(uint64_t client, uint32_t block) const;
  std::vector<uint32_t> owed_by_slow_clients() const;
  std::vector<uint64_t> idle_clients() const;

  uint32_t frame_;
  RenderParams params_;
  BlockGrid grid_;
  std::set<uint64_t> ready_;  // clients that may take blocks
  std::map<uint64_t, ClientState> clients_;
  std::vector<BlockState> blocks_;
  // Blocks nobody holds, in the order they go out; entries whose block is no
  // longer `queued` are stale and skipped.
  std::deque<uint32_t> queue_;
  uint32_t next_assignment_ = 0;
  uint32_t remaining_;  // blocks not yet received
  // Adaptive snr/contrast: per block, NaN until it comes; empty for other methods.
  std::vector<double> pilot_metrics_;
  uint32_t pilots_missing_ = 0;
  std::optional<protocol::Minima> minima_;
  bool overdue_ = false;
  std::set<uint64_t> slow_;  // the clients overdue() was told deliver too slowly
  uint32_t overdue_blocks_ = 0;
};

std::ostream& operator<<(std::ostream& out, const BlockScheduler::Send& send);  // test failures

}  // namespace dtracer
