#include "core/render/adaptive_render.h"

#include <algorithm>
#include <cmath>

#include "core/adaptive/allocation.h"

namespace dtracer {

namespace {

// Under a time limit a method that sets no block minima pilots only for the
// allocation's first statistics: four samples, so that a short frame spends
// most of its time where its pixels need it (the pilot of 16 at max 256 or
// more was a one-client cornell frame's first 1.6 s). A pixel still stops on
// its interval only from stop_minimum on.
uint32_t renderer_pilot(const RenderParams& params) {
  const uint32_t pilot = pilot_samples(params.spp);
  const bool allocates = params.time_limit > 0.0 && params.pilot != PilotMethod::kOff &&
                         !needs_block_minima(params.pilot);
  return allocates ? std::min(pilot, 4u) : pilot;
}

}  // namespace

AdaptiveRenderer::AdaptiveRenderer(const Scene& scene, const TraceScene& trace,
                                   const RenderParams& params)
    : scene_(scene),
      trace_(trace),
      params_(params),
      grid_(params.width, params.height, params.block_width, params.block_height),
      pilot_(renderer_pilot(params)) {}

void AdaptiveRenderer::sample(BlockState& state, const std::vector<PixelSamples>& work,
                              const OutOfTime& out_of_time) {
  state.judged = false;
  const uint64_t rays_before = stats_.rays + stats_.shadow_rays;
  render_samples(
      scene_, trace_, state.block, params_, work, stats_,
      [&](const CameraPacket& packet, const PacketRadiance& radiance) {
        for (int lane = 0; lane < packet.count; ++lane) {
          const uint32_t pixel = packet.pixel[lane];
          state.pixels[pixel].add(radiance[lane], params_.stop_range, packet.sample[lane]);
          state.moments[pixel].add(radiance[lane]);
        }
        state.samples += static_cast<uint64_t>(packet.count);
      },
      out_of_time);
  state.rays += stats_.rays + stats_.shadow_rays - rays_before;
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
// traces faster than packets across pixels (a few per cent of the frame).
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
    variance = variance_of_means(state.moments, state.block.width);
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

// Complete and settled blocks are done; a block past its pilot waits for the minima.
bool AdaptiveRenderer::can_go_on(const BlockState& state) const {
  return !state.complete && !state.settled && (state.pilot_taken < pilot_ || has_minima());
}

AdaptiveRenderer::RoundResult AdaptiveRenderer::run_round(const OutOfTime& out_of_time,
                                                          double rays_left) {
  RoundResult result;
  if (params_.time_limit > 0.0 && rays_left > 0.0 && can_allocate()) {
    allocated_round(rays_left, out_of_time, result);
  } else {
    for (uint32_t index : order_) {
      BlockState& state = blocks_.at(index);
      if (!can_go_on(state)) continue;
      round(index, state, out_of_time, result);
      if (params_.time_limit <= 0.0) break;  // one block at a time
    }
  }
  release_if_all_settled(result);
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
  finish_round(index, state, result);
}

void AdaptiveRenderer::finish_round(uint32_t index, BlockState& state, RoundResult& result) {
  state.settled = update_convergence(state, index);
  if (state.settled && !holds_settled_blocks()) {
    state.complete = true;
    result.completed.push_back(index);
  }
}

// Under a time limit without a target error a settled block is held: its
// pixels still share the allocated rounds (see sharing_pixels), since a block that went as soon as
// its pixels met their 8-bit stop would keep that error to the end while the rest of the time went
// to the few blocks still open. That was a plateau: glossy's 10-s and 43-s frames had the same
// RMSE. With a target error a block goes once it meets its share of E, which is the frame's error.
bool AdaptiveRenderer::holds_settled_blocks() const {
  return params_.time_limit > 0.0 && params_.target_error <= 0.0 &&
         params_.pilot != PilotMethod::kOff;
}

// The frame ends by itself once every block held has settled: they go
// together (a no-op where blocks go as they settle).
void AdaptiveRenderer::release_if_all_settled(RoundResult& result) {
  for (const auto& [index, state] : blocks_) {
    if (!state.complete && !state.settled) return;
  }
  for (uint32_t index : order_) {
    BlockState& state = blocks_.at(index);
    if (state.complete) continue;
    state.complete = true;
    result.completed.push_back(index);
  }
}

// Every block is past its pilot, with its minimum known: the pixels' own
// statistics can say where samples pay. Not for --psm off, which asks for
// the same samples everywhere.
bool AdaptiveRenderer::can_allocate() const {
  return params_.pilot != PilotMethod::kOff && has_minima() && all_piloted();
}

// The pixels of a block that share an allocated round: those below the
// maximum, those that met their stop too, since the interval and half-buffer
// stops judge in 8-bit levels and the frame's error is linear: a pixel past
// its stop may still be where a sample cuts that error most. So does a
// block whose every pixel has stopped (holds_settled_blocks), and the frame
// ends at the limit or once every block has settled. A target error is
// itself a share of the linear error: only the pixels that have not met it
// share, and a block goes once none is left.
std::vector<uint32_t> AdaptiveRenderer::sharing_pixels(const BlockState& state) const {
  std::vector<uint32_t> out;
  if (params_.target_error > 0.0) {
    for (const OpenPixel& open : state.open) out.push_back(open.pixel);
    return out;
  }
  for (uint32_t i = 0; i < state.pixels.size(); ++i) {
    if (state.pixels[i].count < params_.spp) out.push_back(i);
  }
  return out;
}

// The pixels of every block not yet complete share the round's rays
// (allocate_samples; see sharing_pixels). A pixel's deviation is the larger,
// per channel, of its own sample variance and its neighbourhood's (its own
// from a few samples may be 0 by chance), scaled by how much faster than
// independent samples its error has been falling (doubling_ratios): the
// allocation's rule assumes an error of s^2 / n, and the Owen-scrambled
// pixels fall faster, the light's outline faster than a noisy wall, so by s
// alone the outline took the most samples for little error
// (docs/accuracy.md, section 4). Its cost is its block's rays per sample so
// far. A round spends half the rays left, so rounds shrink towards the limit
// and the one it cuts is short, and at most as many as were traced so far,
// so that no round commits the frame on statistics much younger than itself;
// but at least two samples per pixel sharing, so that judging stays a small
// part of a round.
void AdaptiveRenderer::allocated_round(double rays_left, const OutOfTime& out_of_time,
                                       RoundResult& result) {
  std::vector<AllocationPixel> pixels;
  std::vector<std::pair<uint32_t, std::vector<uint32_t>>> sharing;  // block, its pixels sharing
  double cost_sum = 0.0;
  for (uint32_t index : order_) {
    BlockState& state = blocks_.at(index);
    if (!state.complete && !state.judged) finish_round(index, state, result);
    if (state.complete) continue;
    const double cost = state.samples > 0 ? double(state.rays) / double(state.samples) : 1.0;
    const BlockPixels block{state.pixels, state.block.width};
    sharing.emplace_back(index, sharing_pixels(state));
    const std::vector<double> rate = doubling_ratios(state.moments, state.block.width);
    for (uint32_t i : sharing.back().second) {
      const PixelEstimate& p = state.pixels[i];
      const glm::dvec3 v = glm::max(sample_variance(p), neighbourhood_variance(block, i));
      pixels.push_back(
          {std::sqrt((v.x + v.y + v.z) * rate[i]), std::max(cost, 1.0), p.count, params_.spp});
      cost_sum += pixels.back().cost;
    }
  }
  if (pixels.empty()) return;
  // A pixel whose samples agree so far still takes a sixteenth of the mean
  // pixel's rate: it reaches its minimum and stops (else a frame that could
  // converge would wait for its clock), and a light path it has not met yet
  // can still be found. Where nothing varies at all, every pixel is alike.
  double mean_deviation = 0.0;
  for (const AllocationPixel& p : pixels) mean_deviation += p.deviation;
  mean_deviation /= double(pixels.size());
  for (AllocationPixel& p : pixels)
    p.deviation = mean_deviation > 0.0 ? std::max(p.deviation, mean_deviation / 16.0) : 1.0;
  const double traced = double(stats_.rays + stats_.shadow_rays);
  const double round_rays = std::max(std::min(0.5 * rays_left, traced), 2.0 * cost_sum);
  std::vector<uint32_t> next = allocate_samples(pixels, round_rays);
  // Every round takes samples, so every frame ends (rounding could leave a
  // round of tiny shares empty).
  if (std::all_of(next.begin(), next.end(), [](uint32_t n) { return n == 0; }))
    std::fill(next.begin(), next.end(), 1u);
  size_t k = 0;
  for (const auto& [index, shares] : sharing) {
    BlockState& state = blocks_.at(index);
    std::vector<PixelSamples> work;
    for (uint32_t i : shares) {
      if (const uint32_t more = next[k++]; more > 0)
        work.push_back({i, state.pixels[i].count, more});
    }
    if (work.empty()) continue;
    most_rounds_ = std::max(most_rounds_, ++state.rounds);
    sample(state, work, out_of_time);
    finish_round(index, state, result);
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
  out.variance = variance_of_means(state.moments, state.block.width);
  return out;
}

}  // namespace dtracer
