#include "core/adaptive_render.h"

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
      },
      out_of_time);
}

void AdaptiveRenderer::add_block(uint32_t block_index) {
  BlockState& state = blocks_[block_index];
  state.block = grid_.block(block_index);
  state.pixels.assign(state.block.pixel_count(), PixelEstimate{});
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
  const BlockPixels block{state.pixels, state.block.width};
  bool all = true;
  for (uint32_t i = 0; i < state.pixels.size(); ++i) {
    PixelEstimate& p = state.pixels[i];
    if (!p.done) p.done = pixel_converged(block, i, params_, minimum(block_index));
    all = all && p.done;
  }
  return all;
}

AdaptiveRenderer::RoundResult AdaptiveRenderer::run_round(const OutOfTime& out_of_time) {
  RoundResult result;
  const uint32_t step = round_samples(params_.spp);
  for (auto& [index, state] : blocks_) {
    if (state.complete) continue;
    std::vector<PixelSamples> work;
    if (state.pilot_taken < pilot_) {
      for (uint32_t i = 0; i < state.pixels.size(); ++i) {
        if (state.pixels[i].count == state.pilot_taken) work.push_back({i, state.pilot_taken, 1});
      }
      sample(state, work, out_of_time);
      // Counted only if every pixel got it: a time limit may cut a round short.
      bool whole = true;
      for (const PixelEstimate& p : state.pixels) whole = whole && p.count > state.pilot_taken;
      if (!whole) continue;
      if (++state.pilot_taken == pilot_) result.piloted.emplace_back(index, pilot_metric(state));
      if (state.pilot_taken < pilot_ || !has_minima()) continue;
    } else if (!has_minima()) {
      continue;  // waiting for the frame's minima
    } else if (state.judged ? !state.complete : !update_convergence(state, index)) {
      for (uint32_t i = 0; i < state.pixels.size(); ++i) {
        const PixelEstimate& p = state.pixels[i];
        if (!p.done) work.push_back({i, p.count, std::min(step, params_.spp - p.count)});
      }
      sample(state, work, out_of_time);
    }
    if (update_convergence(state, index)) {
      state.complete = true;
      result.completed.push_back(index);
    }
  }
  return result;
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
  return out;
}

}  // namespace dtracer
