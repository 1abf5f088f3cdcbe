// A client's share of an adaptive or time-limited frame: its blocks are
// sampled in rounds over every unconverged pixel of every block, so when
// time runs out no block is starved, and each pixel's samples and stopping
// decision depend on that pixel alone. Under a time limit the pilot itself
// goes one sample per pixel per round across all blocks, for the same
// reason; without one, a block's pilot is a single round.
#pragma once

#include <functional>
#include <map>
#include <vector>

#include "core/adaptive/adaptive.h"
#include "core/render/render.h"

namespace dtracer {

class AdaptiveRenderer {
 public:
  using OutOfTime = std::function<bool()>;

  AdaptiveRenderer(const Scene& scene, const TraceScene& trace, const RenderParams& params);

  // Takes on a block; its pilot is rendered by the next rounds.
  void add_block(uint32_t block_index);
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
  // One round: a pilot sample for every pixel of blocks still in their pilot;
  // once the minima are known, next_samples more for every unconverged pixel.
  RoundResult run_round(const OutOfTime& out_of_time = {});
  bool finished() const;
  std::vector<uint32_t> unfinished_blocks() const;
  BlockRadiance result(uint32_t block_index) const;
  // What the renderer has traced so far.
  const TraceStats& stats() const { return stats_; }
  // Stopping tests made on a pixel's statistics (at or past its minimum).
  uint64_t stop_checks() const { return stop_checks_; }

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
    std::vector<OpenPixel> open;  // in pixel index order
    uint32_t pilot_taken = 0;  // pilot samples every pixel has
    bool complete = false;
    bool judged = false;  // `open` reflects every pixel's current samples
  };
  uint32_t minimum(uint32_t block_index) const;
  uint32_t pilot_round_end(uint32_t pilot_taken) const;
  void sample(BlockState& state, const std::vector<PixelSamples>& work,
              const OutOfTime& out_of_time);
  double pilot_metric(const BlockState& state) const;
  bool update_convergence(BlockState& state, uint32_t block_index);

  const Scene& scene_;
  const TraceScene& trace_;
  RenderParams params_;
  BlockGrid grid_;
  uint32_t pilot_;
  std::map<uint32_t, BlockState> blocks_;  // ordered: rounds visit blocks in index order
  std::vector<uint32_t> minima_;
  TraceStats stats_;
  uint64_t stop_checks_ = 0;
};

}  // namespace dtracer
