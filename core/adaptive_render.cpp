#include "core/adaptive_render.h"

namespace dtracer {

AdaptiveRenderer::AdaptiveRenderer(const Scene& scene, const TraceScene& trace,
                                   const RenderParams& params)
    : scene_(scene),
      trace_(trace),
      params_(params),
      grid_(params.width, params.height, params.block_width, params.block_height) {}

void AdaptiveRenderer::sample(BlockState& state, const std::vector<PixelSamples>& work,
                              const OutOfTime& out_of_time) {
  render_samples(
      scene_, trace_, state.block, params_, work, stats_,
      [&](uint32_t pixel, uint32_t sample, const glm::vec3& radiance) {
        state.pixels[pixel].add(radiance, params_.range, sample);
      },
      out_of_time);
}

double AdaptiveRenderer::add_block(uint32_t block_index, const OutOfTime& out_of_time) {
  BlockState& state = blocks_[block_index];
  state.block = grid_.block(block_index);
  state.pixels.assign(state.block.pixel_count(), PixelEstimate{});
  const uint32_t pilot = pilot_samples(params_.spp);
  std::vector<PixelSamples> work;
  for (uint32_t i = 0; i < state.block.pixel_count(); ++i) work.push_back({i, 0, pilot});
  sample(state, work, out_of_time);
  std::vector<PilotPixel> pilot_pixels(state.pixels.size());
  for (size_t i = 0; i < state.pixels.size(); ++i) {
    const PixelEstimate& p = state.pixels[i];
    pilot_pixels[i] = {p.grey_sum, p.grey_sum_sq, p.count};
  }
  return block_metric(params_.pilot, pilot_pixels);
}

uint32_t AdaptiveRenderer::minimum(uint32_t block_index) const {
  return minima_.empty() ? pilot_samples(params_.spp) : minima_[block_index];
}

bool AdaptiveRenderer::update_convergence(BlockState& state, uint32_t block_index) {
  bool all = true;
  for (PixelEstimate& p : state.pixels) {
    if (!p.done) p.done = pixel_converged(p, params_, minimum(block_index));
    all = all && p.done;
  }
  return all;
}

std::vector<uint32_t> AdaptiveRenderer::run_round(const OutOfTime& out_of_time) {
  std::vector<uint32_t> completed;
  const uint32_t step = round_samples(params_.spp);
  for (auto& [index, state] : blocks_) {
    if (state.complete) continue;
    if (!update_convergence(state, index)) {
      std::vector<PixelSamples> work;
      for (uint32_t i = 0; i < state.pixels.size(); ++i) {
        const PixelEstimate& p = state.pixels[i];
        if (!p.done) work.push_back({i, p.count, std::min(step, params_.spp - p.count)});
      }
      sample(state, work, out_of_time);
    }
    if (update_convergence(state, index)) {
      state.complete = true;
      completed.push_back(index);
    }
  }
  return completed;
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
