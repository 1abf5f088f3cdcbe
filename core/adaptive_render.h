// A client's share of an adaptive or time-limited frame: its blocks are
// sampled in rounds over every unconverged pixel of every block (the first
// round is the pilot), so when time runs out no block is starved, and each
// pixel's samples and stopping decision depend on that pixel alone.
#pragma once

#include <functional>
#include <map>
#include <vector>

#include "core/adaptive.h"
#include "core/render.h"

namespace dtracer {

class AdaptiveRenderer {
 public:
  using OutOfTime = std::function<bool()>;

  AdaptiveRenderer(const Scene& scene, const TraceScene& trace, const RenderParams& params);

  // Takes on a block and renders its pilot round; returns the block's pilot
  // metric (block_metric of the method).
  double add_block(uint32_t block_index, const OutOfTime& out_of_time = {});
  // The frame's per-block minima (block_minima over all blocks). Methods that
  // do not need them use the pilot count.
  void set_minima(std::vector<uint32_t> minima) { minima_ = std::move(minima); }
  bool has_minima() const { return !minima_.empty() || !needs_block_minima(params_.pilot); }

  // One round over the unconverged pixels of every block; returns the blocks
  // that became complete in it (all pixels stopped).
  std::vector<uint32_t> run_round(const OutOfTime& out_of_time = {});
  bool finished() const;
  std::vector<uint32_t> unfinished_blocks() const;
  BlockRadiance result(uint32_t block_index) const;

 private:
  struct BlockState {
    Block block;
    std::vector<PixelEstimate> pixels;
    bool complete = false;
  };
  uint32_t minimum(uint32_t block_index) const;
  void sample(BlockState& state, const std::vector<PixelSamples>& work,
              const OutOfTime& out_of_time);
  bool update_convergence(BlockState& state, uint32_t block_index);

  const Scene& scene_;
  const TraceScene& trace_;
  RenderParams params_;
  BlockGrid grid_;
  std::map<uint32_t, BlockState> blocks_;  // ordered: rounds visit blocks in index order
  std::vector<uint32_t> minima_;
  TraceStats stats_;
};

}  // namespace dtracer
