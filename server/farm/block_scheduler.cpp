#include "server/farm/block_scheduler.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/adaptive/adaptive.h"

namespace dtracer {

std::ostream& operator<<(std::ostream& out, const BlockScheduler::Send& send) {
  using What = BlockScheduler::Send::What;
  switch (send.what) {
    case What::kRender:
      return out << "RENDER to " << send.client;
    case What::kMinima:
      return out << "MINIMA to " << send.client;
    case What::kAssign:
    case What::kCancel:
      out << (send.what == What::kAssign ? "ASSIGN" : "CANCEL");
      for (uint32_t b : send.blocks) out << " " << b;
      return out << " to " << send.client;
  }
  return out;
}

BlockScheduler::BlockScheduler(uint32_t frame, const RenderParams& params)
    : frame_(frame), params_(params), grid_(block_grid(params)) {
  params_.pilot = effective_pilot(params);
  blocks_.resize(grid_.block_count());
  remaining_ = grid_.block_count();
  for (uint32_t b = 0; b < grid_.block_count(); ++b) {
    queue_.push_back(b);
    blocks_[b].queued = true;
  }
  if (needs_block_minima(params_.pilot)) {
    pilot_metrics_.assign(grid_.block_count(), std::nan(""));
    pilots_missing_ = grid_.block_count();
  }
}

std::vector<uint32_t> BlockScheduler::held_by(uint64_t id) const {
  std::vector<uint32_t> out;
  const auto found = clients_.find(id);
  if (found == clients_.end()) return out;
  for (const auto& [key, block] : found->second.held) out.push_back(block);
  return out;
}

bool BlockScheduler::workable(uint32_t block) const {
  return !(in_pilot_phase() && !std::isnan(pilot_metrics_[block]));
}

BlockScheduler::ClientState& BlockScheduler::client(uint64_t id) {
  ClientState& state = clients_[id];
  if (state.ever.empty()) state.ever.assign(grid_.block_count(), false);
  return state;
}

const BlockScheduler::ClientState* BlockScheduler::find_client(uint64_t id) const {
  const auto found = clients_.find(id);
  return found == clients_.end() ? nullptr : &found->second;
}

void BlockScheduler::hold(uint64_t id, uint32_t block, uint32_t assignment) {
  ClientState& state = client(id);
  const HoldKey key = hold_key(assignment, block);
  state.held[key] = block;
  state.ever[block] = true;
  state.workable += workable(block);
  blocks_[block].holders[id] = key;
  blocks_[block].queued = false;
}

void BlockScheduler::release(uint64_t id, uint32_t block) {
  BlockState& state = blocks_[block];
  const auto holder = state.holders.find(id);
  if (holder == state.holders.end()) return;
  ClientState& owner = clients_.at(id);
  owner.held.erase(holder->second);
  owner.workable -= workable(block);
  state.holders.erase(holder);
}

// What a client is told of blocks it now holds: RENDER before its first,
// MINIMA before any once they are known, then one ASSIGN (increasing, the
// order it renders them).
void BlockScheduler::announce(uint64_t id, std::vector<uint32_t> blocks, Sends& sends) {
  if (blocks.empty()) return;
  ClientState& state = client(id);
  if (!state.rendered) {
    sends.push_back({Send::What::kRender, id, {}});
    state.rendered = true;
  }
  if (minima_ && !state.has_minima) {
    sends.push_back({Send::What::kMinima, id, {}});
    state.has_minima = true;
  }
  std::sort(blocks.begin(), blocks.end());
  sends.push_back({Send::What::kAssign, id, std::move(blocks)});
}

void BlockScheduler::assign(uint64_t id, std::vector<uint32_t> blocks, Sends& sends) {
  if (blocks.empty()) return;
  const uint32_t assignment = next_assignment_++;
  for (uint32_t b : blocks) hold(id, b, assignment);
  announce(id, std::move(blocks), sends);
}

// Another copy came first (or the block moved): the other holders drop theirs.
void BlockScheduler::cancel_elsewhere(uint32_t block, uint64_t keeper, Sends& sends,
                                      std::vector<uint64_t>& cancelled) {
  std::vector<uint64_t> others;
  for (const auto& [holder, key] : blocks_[block].holders) {
    if (holder != keeper) others.push_back(holder);
  }
  for (uint64_t holder : others) {
    release(holder, block);
    sends.push_back({Send::What::kCancel, holder, {block}});
    cancelled.push_back(holder);
  }
}

// The first queued block there is work on (before MINIMA: one still without
// its pilot); stale entries at the front go.
std::optional<uint32_t> BlockScheduler::next_queued() {
  while (!queue_.empty() && !blocks_[queue_.front()].queued) queue_.pop_front();
  for (uint32_t b : queue_) {
    if (blocks_[b].queued && workable(b)) return b;
  }
  return std::nullopt;
}

// Everything queued, in queue order, and the queue emptied.
std::vector<uint32_t> BlockScheduler::take_queue() {
  std::vector<uint32_t> out;
  for (uint32_t b : queue_) {
    if (!blocks_[b].queued) continue;
    blocks_[b].queued = false;  // a stale second entry is skipped
    out.push_back(b);
  }
  queue_.clear();
  return out;
}

// A block one other client holds alone, to render as well: the last of the
// one with the most such blocks (the work only it would do), the one given
// out longest ago among equals.
std::optional<uint32_t> BlockScheduler::backup_for(uint64_t thief) const {
  std::optional<uint32_t> best;
  std::pair<uint32_t, HoldKey> best_rank{0, 0};  // (its work alone, ~key): larger is better
  for (uint64_t victim : ready_) {
    const ClientState* state = find_client(victim);
    if (victim == thief || state == nullptr) continue;
    std::optional<std::pair<HoldKey, uint32_t>> last;  // its last block held alone
    uint32_t alone = 0;
    for (const auto& [key, block] : state->held) {
      if (!workable(block) || blocks_[block].holders.size() != 1) continue;
      ++alone;
      last = {key, block};
    }
    if (!last) continue;
    const std::pair<uint32_t, HoldKey> rank{alone, ~last->first};
    if (!best || rank > best_rank) {
      best = last->second;
      best_rank = rank;
    }
  }
  return best;
}

uint32_t BlockScheduler::refill_target() const {
  const auto clients = static_cast<uint32_t>(std::max<size_t>(1, ready_.size()));
  return std::clamp(remaining_ / (4 * clients), kAhead, kMostAhead);
}

// A queued frame's client that runs low takes from the queue, then backups.
void BlockScheduler::refill(uint64_t id, Sends& sends) {
  if (timed() || complete() || ready_.count(id) == 0) return;
  const uint32_t target = refill_target();
  if (client(id).workable >= std::max(kAhead, target / 2)) return;
  const uint32_t assignment = next_assignment_;
  std::vector<uint32_t> picked;
  while (client(id).workable < target) {
    std::optional<uint32_t> next = next_queued();
    // Backups one at a time, as the first copy's holder may still be first.
    if (!next && client(id).workable < kAhead) next = backup_for(id);
    if (!next) break;
    hold(id, *next, assignment);  // held at once, so that the next pick sees it
    picked.push_back(*next);
  }
  if (picked.empty()) return;
  ++next_assignment_;
  announce(id, std::move(picked), sends);
}

// Round robin over `takers` (the ready clients, in id order, unless given),
// one ASSIGN each.
void BlockScheduler::deal(const std::vector<uint32_t>& blocks, Sends& sends,
                          std::optional<std::vector<uint64_t>> given_takers) {
  const std::vector<uint64_t> takers =
      given_takers ? std::move(*given_takers) : std::vector<uint64_t>(ready_.begin(), ready_.end());
  if (takers.empty()) return;
  std::vector<std::vector<uint32_t>> shares(takers.size());
  for (size_t i = 0; i < blocks.size(); ++i) shares[i % takers.size()].push_back(blocks[i]);
  for (size_t i = 0; i < takers.size(); ++i) assign(takers[i], std::move(shares[i]), sends);
}

// A joiner of a time-limited frame takes, from every client that holds
// blocks, the last 1/(holders + 1) of them.
void BlockScheduler::take_share(uint64_t joiner, Sends& sends) {
  std::vector<uint64_t> holders;
  for (uint64_t id : ready_) {
    const ClientState* state = find_client(id);
    if (id != joiner && state != nullptr && !state->held.empty()) holders.push_back(id);
  }
  std::vector<uint32_t> taken;
  for (uint64_t id : holders) {
    const ClientState& state = clients_.at(id);
    const size_t share = state.held.size() / (holders.size() + 1);
    std::vector<uint32_t> moved;
    for (auto it = state.held.rbegin(); moved.size() < share; ++it) moved.push_back(it->second);
    if (moved.empty()) continue;
    for (uint32_t b : moved) release(id, b);
    std::sort(moved.begin(), moved.end());
    taken.insert(taken.end(), moved.begin(), moved.end());
    sends.push_back({Send::What::kCancel, id, std::move(moved)});
  }
  assign(joiner, std::move(taken), sends);
}

BlockScheduler::Sends BlockScheduler::start(std::span<const uint64_t> ready_clients) {
  Sends sends;
  ready_.insert(ready_clients.begin(), ready_clients.end());
  if (ready_.empty()) return sends;
  if (timed()) {
    deal(take_queue(), sends);
  } else {
    for (uint64_t id : ready_) refill(id, sends);
  }
  return sends;
}

BlockScheduler::Sends BlockScheduler::client_ready(uint64_t id, double elapsed) {
  Sends sends;
  ready_.insert(id);
  if (!timed()) {
    refill(id, sends);
    return sends;
  }
  // What nobody holds (all of it, if nobody was ready), then a share.
  assign(id, take_queue(), sends);
  if (elapsed < params_.time_limit / 2) take_share(id, sends);
  return sends;
}

BlockScheduler::Sends BlockScheduler::client_lost(uint64_t id) {
  Sends sends;
  ready_.erase(id);
  std::vector<uint32_t> orphans;  // held by nobody else now
  for (uint32_t b : held_by(id)) {
    release(id, b);
    if (blocks_[b].holders.empty()) orphans.push_back(b);
  }
  clients_.erase(id);
  if (timed() && !ready_.empty()) {
    deal(orphans, sends);
    return sends;
  }
  // Back at the queue's front, in the order they were held.
  for (auto it = orphans.rbegin(); it != orphans.rend(); ++it) {
    queue_.push_front(*it);
    blocks_[*it].queued = true;
  }
  for (uint64_t survivor : ready_) refill(survivor, sends);
  return sends;
}

bool BlockScheduler::owned(uint64_t id, uint32_t block) const {
  const auto found = clients_.find(id);
  return block < grid_.block_count() && found != clients_.end() && found->second.ever[block];
}

BlockScheduler::Outcome BlockScheduler::block_received(uint64_t id, uint32_t block,
                                                       double elapsed) {
  if (!owned(id, block)) return {Receipt::kNotOwned, {}};
  BlockState& state = blocks_[block];
  if (state.received) return {Receipt::kRepeat, {}};
  state.received = true;
  --remaining_;
  Outcome outcome;
  std::vector<uint64_t> cancelled;
  cancel_elsewhere(block, id, outcome.sends, cancelled);
  release(id, block);
  state.queued = false;  // if its holders were lost before it came
  refill(id, outcome.sends);
  for (uint64_t holder : cancelled) refill(holder, outcome.sends);
  const bool idle = clients_.at(id).held.empty() && ready_.count(id) > 0;
  if (timed() && idle && !overdue_ && elapsed < params_.time_limit / 2) {
    take_share(id, outcome.sends);  // its share settled early: it helps the others
  }
  // Past the overdue mark a client that has delivered everything backs up
  // what the others still owe.
  if (overdue_ && idle) assign(id, owed_by_slow_clients(), outcome.sends);
  return outcome;
}

// Owed blocks (not received) held by a slow client alone, increasing.
std::vector<uint32_t> BlockScheduler::owed_by_slow_clients() const {
  std::vector<uint32_t> owed;
  for (uint32_t b = 0; b < blocks_.size(); ++b) {
    const BlockState& state = blocks_[b];
    if (state.received || state.holders.size() != 1) continue;
    if (slow_.count(state.holders.begin()->first) > 0) owed.push_back(b);
  }
  return owed;
}

// Ready clients that hold nothing, in id order.
std::vector<uint64_t> BlockScheduler::idle_clients() const {
  std::vector<uint64_t> idle;
  for (uint64_t id : ready_) {
    const ClientState* state = find_client(id);
    if (state == nullptr || state->held.empty()) idle.push_back(id);
  }
  return idle;
}

BlockScheduler::Sends BlockScheduler::overdue(std::span<const uint64_t> slow) {
  Sends sends;
  if (!timed() || overdue_) return sends;
  overdue_ = true;
  slow_.insert(slow.begin(), slow.end());
  const std::vector<uint32_t> owed = owed_by_slow_clients();
  overdue_blocks_ = static_cast<uint32_t>(owed.size());
  deal(owed, sends, idle_clients());
  return sends;
}

BlockScheduler::Outcome BlockScheduler::pilot_received(uint64_t id, uint32_t block, double metric) {
  // A frame that wants no pilots has none that are anyone's to send.
  if (!wants_pilots() || !owned(id, block)) return {Receipt::kNotOwned, {}};
  if (!std::isnan(pilot_metrics_[block])) return {Receipt::kRepeat, {}};
  Outcome outcome;
  // The piloting client keeps the block (its samples are there); backup
  // copies elsewhere are dropped. It is no longer work before MINIMA.
  std::vector<uint64_t> cancelled;
  if (blocks_[block].holders.count(id) > 0) cancel_elsewhere(block, id, outcome.sends, cancelled);
  for (const auto& [holder, key] : blocks_[block].holders) --clients_.at(holder).workable;
  pilot_metrics_[block] = metric;
  if (--pilots_missing_ > 0) {
    refill(id, outcome.sends);
    for (uint64_t holder : cancelled) refill(holder, outcome.sends);
    return outcome;
  }
  // Thesis eq. 4.4 needs the worst block of the whole frame: only now can
  // every block's minimum be fixed, the same whatever the client count.
  minima_ = protocol::Minima{frame_, block_minima(pilot_metrics_, params_.spp)};
  for (auto& [holder, state] : clients_) {
    state.workable = static_cast<uint32_t>(state.held.size());  // every held block is work again
    if (state.held.empty()) continue;
    outcome.sends.push_back({Send::What::kMinima, holder, {}});
    state.has_minima = true;
  }
  for (uint64_t client_id : ready_) refill(client_id, outcome.sends);
  return outcome;
}

}  // namespace dtracer
