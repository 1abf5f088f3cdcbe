// A client's blocks of an adaptive or time-limited frame, sampled in rounds.
// Without a time limit a round works on one block, the first taken on that
// can go on, so that blocks are finished (and sent) one after another and
// the ones not yet begun can still go to another client; a block's pilot is
// a single round, and each pixel's samples and stopping decision depend on
// that pixel's block alone, never on which other blocks the renderer holds.
// Under a time limit every round goes over every block, so that when time
// runs out none is starved: the pilot one sample per pixel per round (a
// block's first round taken whole however late it comes, so that every pixel
// has a sample); then, once the caller says how many rays its time still
// allows, each round's rays are shared out over all the blocks' pixels
// by allocate_samples (core/adaptive/allocation.h), so that the time left
// goes to the frame's worst pixels, wherever they are; a block whose pixels
// have all stopped keeps its share until every block has stopped (or the
// time is up), then they all go.
#pragma once

#include <functional>
#include <map>
#include <vector>

#include "core/adaptive/adaptive.h"
#include "core/frame/error_estimate.h"
#include "core/render/render.h"

namespace dtracer {

class AdaptiveRenderer {
 public:
  using OutOfTime = std::function<bool()>;

  AdaptiveRenderer(const Scene& scene, const TraceScene& trace, const RenderParams& params);

  // Takes on a block; its pilot is rendered by the next rounds.
  void add_block(uint32_t block_index);
  // Lets a block go (sent, or no longer wanted): it is neither sampled nor
  // listed any more.
  void remove_block(uint32_t block_index);
  // The frame's per-block minima (block_minima over all blocks). Methods that
  // do not need them use the pilot count.
  void set_minima(std::vector<uint32_t> minima) { minima_ = std::move(minima); }
  bool has_minima() const { return !minima_.empty() || !needs_block_minima(params_.pilot); }
  // Every block taken on has its pilot, so its metric is known.
  bool all_piloted() const;

  struct RoundResult {
    std::vector<std::pair<uint32_t, double>> piloted;  // blocks whose pilot just finished, metric
    std::vector<uint32_t> completed;                   // blocks whose every pixel has stopped
  };
  // One round (of every block under a time limit, else of the first one that
  // can go on): a pilot sample for every pixel of blocks still in their pilot;
  // once the minima are known, next_samples more for every unconverged pixel.
  // Under a time limit `rays_left`, the rays the time left allows at the rate
  // so far (0: not known yet), sizes an allocated round instead.
  RoundResult run_round(const OutOfTime& out_of_time = {}, double rays_left = 0.0);
  bool finished() const;
  std::vector<uint32_t> unfinished_blocks() const;
  BlockRadiance result(uint32_t block_index) const;
  // What the renderer has traced so far.
  const TraceStats& stats() const { return stats_; }
  // Stopping tests made on a pixel's statistics (at or past its minimum).
  uint64_t stop_checks() const { return stop_checks_; }
  // The most rounds any block took so far.
  uint32_t most_rounds() const { return most_rounds_; }

 private:
  // A pixel that has not stopped, and the samples it takes next (its
  // next_samples when last judged).
  struct OpenPixel {
    uint32_t pixel;
    uint32_t next;
  };
  struct BlockState {
    Block block;
    std::vector<PixelEstimate> pixels;
    std::vector<PixelMoments> moments;  // the same samples, for the error estimate
    std::vector<OpenPixel> open;        // in pixel index order
    uint32_t pilot_taken = 0;           // pilot samples every pixel has
    uint32_t rounds = 0;
    uint64_t rays = 0, samples = 0;  // traced for the block so far: its cost per sample
    bool complete = false;           // gone, or about to: its last round is over
    bool settled = false;            // every pixel has stopped (or is at the maximum)
    bool judged = false;             // `open` reflects every pixel's current samples
  };
  uint32_t minimum(uint32_t block_index) const;
  uint32_t pilot_round_end(uint32_t pilot_taken) const;
  void sample(BlockState& state, const std::vector<PixelSamples>& work,
              const OutOfTime& out_of_time);
  double pilot_metric(const BlockState& state) const;
  bool update_convergence(BlockState& state, uint32_t block_index);
  bool can_go_on(const BlockState& state) const;
  void round(uint32_t index, BlockState& state, const OutOfTime& out_of_time, RoundResult& result);
  bool can_allocate() const;
  std::vector<uint32_t> sharing_pixels(const BlockState& state) const;
  void allocated_round(double rays_left, const OutOfTime& out_of_time, RoundResult& result);
  void finish_round(uint32_t index, BlockState& state, RoundResult& result);
  bool holds_settled_blocks() const;
  void release_if_all_settled(RoundResult& result);

  const Scene& scene_;
  const TraceScene& trace_;
  RenderParams params_;
  BlockGrid grid_;
  uint32_t pilot_;
  std::map<uint32_t, BlockState> blocks_;
  std::vector<uint32_t> order_;  // the blocks in the order taken on: rounds visit them so
  std::vector<uint32_t> minima_;
  TraceStats stats_;
  uint64_t stop_checks_ = 0;
  uint32_t most_rounds_ = 0;
};

}  // namespace dtracer
