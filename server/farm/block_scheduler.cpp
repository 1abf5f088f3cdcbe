#include "server/farm/block_scheduler.h"

#include <cmath>

#include "core/adaptive/adaptive.h"

namespace dtracer {

std::ostream& operator<<(std::ostream& out, const BlockScheduler::Send& send) {
  if (send.what == BlockScheduler::Send::What::kMinima) return out << "MINIMA to " << send.client;
  return out << "RENDER rank " << send.rank << " to " << send.client;
}

BlockScheduler::BlockScheduler(uint32_t frame, const RenderParams& params, Balance balance)
    : frame_(frame), params_(params), grid_(block_grid(params)) {
  params_.pilot = effective_pilot(params);
  dynamic_ = balance == Balance::kDynamic && params_.pilot == PilotMethod::kOff &&
             params_.time_limit == 0.0;
  received_.assign(grid_.block_count(), 0);
  remaining_ = grid_.block_count();
  if (needs_block_minima(params_.pilot)) {
    pilot_metrics_.assign(grid_.block_count(), std::nan(""));
    pilots_missing_ = grid_.block_count();
  }
}

protocol::RenderJob BlockScheduler::job(uint32_t rank) const {
  return {frame_, client_count_, rank, params_};
}

std::vector<BlockScheduler::Send> BlockScheduler::start(std::span<const uint64_t> ready_clients) {
  std::vector<Send> sends;
  ready_.insert(ready_clients.begin(), ready_clients.end());
  if (!ready_.empty()) dispatch(sends);
  return sends;
}

// Fixes N and the ranks for the frame: every ready client takes one.
void BlockScheduler::dispatch(std::vector<Send>& sends) {
  dispatched_ = true;
  if (dynamic_) {
    // b mod N with N = the block count: a rank is one block. Two each keep
    // a client busy while the next one is on its way.
    client_count_ = grid_.block_count();
    for (int round = 0; round < 2; ++round) {
      for (uint64_t client : ready_) hand_out_next(client, sends);
    }
    return;
  }
  client_count_ = static_cast<uint32_t>(ready_.size());
  uint32_t rank = 0;
  for (uint64_t client : ready_) assign_rank(client, rank++, sends);
}

void BlockScheduler::hand_out_next(uint64_t client, std::vector<Send>& sends) {
  if (next_rank_ < client_count_) assign_rank(client, next_rank_++, sends);
}

void BlockScheduler::assign_rank(uint64_t client, uint32_t rank, std::vector<Send>& sends) {
  ranks_of_[client].insert(rank);
  sends.push_back({Send::What::kRender, client, rank});
  // A rank taken over after MINIMA went out: its new client was not told.
  if (minima_) sends.push_back({Send::What::kMinima, client});
}

std::vector<BlockScheduler::Send> BlockScheduler::client_ready(uint64_t client) {
  std::vector<Send> sends;
  ready_.insert(client);
  if (!dispatched_) {
    dispatch(sends);
    return sends;
  }
  // A client that arrives while ranks are orphaned takes them all; otherwise
  // it joins from the next frame (N and ranks are fixed per frame), or, with
  // the work queue, takes blocks from it at once.
  for (uint32_t rank : orphan_ranks_) assign_rank(client, rank, sends);
  orphan_ranks_.clear();
  if (dynamic_) {
    hand_out_next(client, sends);
    hand_out_next(client, sends);
  }
  return sends;
}

// Every rank the lost client held goes again, received blocks or not: a rank
// is all a RENDER can name, and the repeats are dropped as they come back.
std::vector<BlockScheduler::Send> BlockScheduler::client_lost(uint64_t client) {
  std::vector<Send> sends;
  ready_.erase(client);
  const auto lost = ranks_of_.find(client);
  if (lost == ranks_of_.end()) return sends;
  const std::vector<uint32_t> ranks(lost->second.begin(), lost->second.end());
  ranks_of_.erase(lost);
  if (ready_.empty()) {
    orphan_ranks_.insert(orphan_ranks_.end(), ranks.begin(), ranks.end());
    return sends;
  }
  // Round robin over the survivors in id order, whether they hold ranks or not.
  const std::vector<uint64_t> survivors(ready_.begin(), ready_.end());
  for (size_t i = 0; i < ranks.size(); ++i) {
    assign_rank(survivors[i % survivors.size()], ranks[i], sends);
  }
  return sends;
}

std::vector<BlockScheduler::Send> BlockScheduler::done_received(uint64_t client) {
  std::vector<Send> sends;
  if (dynamic_) hand_out_next(client, sends);
  return sends;
}

bool BlockScheduler::owns(uint64_t client, uint32_t block) const {
  const auto ranks = ranks_of_.find(client);
  return ranks != ranks_of_.end() && ranks->second.count(block % client_count_) > 0;
}

BlockScheduler::Receipt BlockScheduler::block_received(uint64_t client, uint32_t block) {
  if (block >= received_.size() || !owns(client, block)) return Receipt::kNotOwned;
  if (received_[block]) return Receipt::kRepeat;
  received_[block] = 1;
  --remaining_;
  return Receipt::kAccepted;
}

BlockScheduler::PilotReceipt BlockScheduler::pilot_received(uint64_t client, uint32_t block,
                                                            double metric) {
  // A frame that wants no pilots has none that are anyone's to send.
  if (block >= pilot_metrics_.size() || !owns(client, block)) return {Receipt::kNotOwned, {}};
  if (!std::isnan(pilot_metrics_[block])) return {Receipt::kRepeat, {}};
  pilot_metrics_[block] = metric;
  if (--pilots_missing_ > 0) return {Receipt::kAccepted, {}};
  // Thesis eq. 4.4 needs the worst block of the whole frame: only now can
  // every block's minimum be fixed, the same whatever the client count.
  minima_ = protocol::Minima{frame_, block_minima(pilot_metrics_, params_.spp)};
  PilotReceipt receipt;
  for (const auto& [holder, ranks] : ranks_of_) {
    receipt.sends.push_back({Send::What::kMinima, holder});
  }
  return receipt;
}

}  // namespace dtracer
