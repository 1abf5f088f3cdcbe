#include "core/render/adaptive_render.h"

#include <algorithm>

namespace dtracer {

AdaptiveRenderer::AdaptiveRenderer(const Scene& scene, const TraceScene& trace,
                                   const RenderParams& params)
    : scene_(scene),
      trace_(trace),
      params_(params),
      grid_(params.width, params.height, params.block_width, params.block_height),
      pilot_(pilot_samples(params.spp)) {}

void AdaptiveRenderer::sample(BlockState& state, const std::vector<PixelSamples>& work,
                              const OutOfTime& out_of_time) {
  state.judged = false;
  render_samples(
      scene_, trace_, state.block, params_, work, stats_,
      [&](uint32_t pixel, uint32_t sample, const glm::vec3& radiance) {
        state.pixels[pixel].add(radiance, params_.stop_range, sample);
        state.moments[pixel].add(radiance);
      },
      out_of_time);
}

void AdaptiveRenderer::add_block(uint32_t block_index) {
  if (blocks_.count(block_index) == 0) order_.push_back(block_index);
  BlockState& state = blocks_[block_index];
  state.block = grid_.block(block_index);
  state.pixels.assign(state.block.pixel_count(), PixelEstimate{});
  state.moments.assign(state.block.pixel_count(), PixelMoments{});
  state.open.resize(state.pixels.size());
  for (uint32_t i = 0; i < state.open.size(); ++i) state.open[i] = {i, 0};
}

void AdaptiveRenderer::remove_block(uint32_t block_index) {
  if (blocks_.erase(block_index) > 0) std::erase(order_, block_index);
}

// Under a time limit the pilot goes one sample per pixel per round, so that
// a cut leaves every block within one sample of the others. Without one it
// goes in a single round: packets of one pixel's samples, which Embree
// traces faster than packets across eight pixels (a few per cent of the frame).
uint32_t AdaptiveRenderer::pilot_round_end(uint32_t pilot_taken) const {
  return params_.time_limit > 0.0 ? pilot_taken + 1 : pilot_;
}

bool AdaptiveRenderer::all_piloted() const {
  for (const auto& [index, state] : blocks_) {
    if (state.pilot_taken < pilot_) return false;
  }
  return true;
}

double AdaptiveRenderer::pilot_metric(const BlockState& state) const {
  std::vector<PilotPixel> pixels;
  pixels.reserve(state.pixels.size());
  for (const PixelEstimate& p : state.pixels)
    pixels.push_back({p.grey_sum, p.grey_sum_sq, p.count});
  return block_metric(params_.pilot, pixels);
}

uint32_t AdaptiveRenderer::minimum(uint32_t block_index) const {
  return stop_minimum(minima_.empty() ? pilot_ : minima_[block_index], params_.spp);
}

bool AdaptiveRenderer::update_convergence(BlockState& state, uint32_t block_index) {
  state.judged = true;
  BlockPixels block{state.pixels, state.block.width};
  std::vector<float> variance;  // the target's measure, once per round
  if (params_.target_error > 0.0) {
    variance = variance_of_means(state.moments);
    block.variance = variance;
    block.deviation = error_deviation(variance, state.pixels);
  }
  const uint32_t least = minimum(block_index);
  // Only the open pixels are judged: a stopped pixel stays stopped.
  std::erase_if(state.open, [&](OpenPixel& open) {
    const uint32_t count = state.pixels[open.pixel].count;
    stop_checks_ += count >= least && count < params_.spp;  // at the maximum it just stops
    open.next = next_samples(block, open.pixel, params_, least);
    return open.next == 0;
  });
  return state.open.empty();
}

// Complete blocks are done; a block past its pilot waits for the minima.
bool AdaptiveRenderer::can_go_on(const BlockState& state) const {
  return !state.complete && (state.pilot_taken < pilot_ || has_minima());
}

AdaptiveRenderer::RoundResult AdaptiveRenderer::run_round(const OutOfTime& out_of_time) {
  RoundResult result;
  for (uint32_t index : order_) {
    BlockState& state = blocks_.at(index);
    if (!can_go_on(state)) continue;
    round(index, state, out_of_time, result);
    if (params_.time_limit <= 0.0) break;  // one block at a time
  }
  return result;
}

void AdaptiveRenderer::round(uint32_t index, BlockState& state, const OutOfTime& out_of_time,
                             RoundResult& result) {
  most_rounds_ = std::max(most_rounds_, ++state.rounds);
  std::vector<PixelSamples> work;
  if (state.pilot_taken < pilot_) {
    const uint32_t target = pilot_round_end(state.pilot_taken);
    for (uint32_t i = 0; i < state.pixels.size(); ++i) {
      const uint32_t count = state.pixels[i].count;
      if (count < target) work.push_back({i, count, target - count});
    }
    // A block's first round is taken whole, however late it comes (a block
    // handed over after the time limit): every pixel gets a sample.
    // out_of_time is still asked between packets (the caller's heartbeat
    // runs there), only not obeyed.
    const OutOfTime whole = [&out_of_time] {
      if (out_of_time) out_of_time();
      return false;
    };
    sample(state, work, state.pilot_taken == 0 ? whole : out_of_time);
    // Counted only if every pixel got it: a time limit may cut a round short.
    bool whole_round = true;
    for (const PixelEstimate& p : state.pixels) whole_round = whole_round && p.count >= target;
    if (!whole_round) return;
    state.pilot_taken = target;
    if (state.pilot_taken == pilot_) result.piloted.emplace_back(index, pilot_metric(state));
    if (state.pilot_taken < pilot_ || !has_minima()) return;
  } else if (state.judged ? !state.complete : !update_convergence(state, index)) {
    work.reserve(state.open.size());
    for (const OpenPixel& open : state.open) {
      work.push_back({open.pixel, state.pixels[open.pixel].count, open.next});
    }
    sample(state, work, out_of_time);
  }
  if (update_convergence(state, index)) {
    state.complete = true;
    result.completed.push_back(index);
  }
}

bool AdaptiveRenderer::finished() const {
  for (const auto& [index, state] : blocks_) {
    if (!state.complete) return false;
  }
  return true;
}

std::vector<uint32_t> AdaptiveRenderer::unfinished_blocks() const {
  std::vector<uint32_t> out;
  for (const auto& [index, state] : blocks_) {
    if (!state.complete) out.push_back(index);
  }
  return out;
}

BlockRadiance AdaptiveRenderer::result(uint32_t block_index) const {
  const BlockState& state = blocks_.at(block_index);
  BlockRadiance out;
  out.rgb.reserve(state.pixels.size() * 3);
  for (const PixelEstimate& p : state.pixels) {
    const glm::vec3 mean = p.mean();
    out.rgb.insert(out.rgb.end(), {mean.x, mean.y, mean.z});
    out.samples.push_back(p.count);
  }
  out.variance = variance_of_means(state.moments);
  return out;
}

}  // namespace dtracer
