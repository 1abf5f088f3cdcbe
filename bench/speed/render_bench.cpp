// Render throughput on one single-threaded client, as Google Benchmark cases:
//   build/dtracer_bench [--benchmark_filter=...]
// Counters: rays/s (closest + shadow), camera_rays/s (= paths/s),
// `occupancy` (active lanes per traced packet), and `ceiling_ratio`: the
// kernel's rays/s over raw Embree's on the very same rays (recorded packets
// traced again with nothing else done). Times are the thread's CPU time.
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <type_traits>

#include "bench/speed/bench_scene.h"
#include "core/render/render.h"
#include "core/sampling/pixel_sampler.h"
#include "core/sampling/rng.h"
#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

using bench::frame_params;
using bench::LoadedScene;
using bench::scene_at;
using bench::scene_named;

// The thread's CPU time: the machine is shared (other builds, other
// clients), and a render descheduled for a while has not worked for it.
double cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Renders every `stride`-th block; returns CPU seconds and fills `stats`. The
// kernel alone on a sample of blocks, not a client's frame, so not the
// client session's loop over the blocks it was assigned (client/session).
double render_blocks(LoadedScene& s, const RenderParams& p, uint32_t stride, TraceStats& stats) {
  const BlockGrid grid = block_grid(p);
  const double start = cpu_seconds();
  for (uint32_t b = 0; b < grid.block_count(); b += stride) {
    benchmark::DoNotOptimize(render_block(s.scene, *s.trace, grid.block(b), p, &stats));
  }
  return cpu_seconds() - start;
}

// Kernel rays/s divided by raw Embree rays/s on the same recorded rays: the
// least CPU time of each over kCeilingRounds alternating runs. The machine is
// a shared virtual one, and a single run of either swings by up to 1.5x (its
// neighbours' caches and memory traffic), so one pair of runs gave ratios
// from 0.45 to 0.79 on the same build.
constexpr int kCeilingRounds = 5;

// Traces the recorded packets again, a chunk at a time: a trace overwrites a
// packet's hits and ray ends, so each chunk is copied (untimed) and traced.
double replay_seconds(LoadedScene& s, const std::vector<RecordedPacket>& recorded) {
  constexpr size_t kChunk = 4096;
  ScopedFlushDenormals flush;
  std::vector<RecordedPacket> chunk;
  double seconds = 0.0;
  for (size_t first = 0; first < recorded.size(); first += kChunk) {
    chunk.assign(recorded.begin() + first,
                 recorded.begin() + std::min(recorded.size(), first + kChunk));
    const double start = cpu_seconds();
    for (RecordedPacket& packet : chunk) RayPacket::replay(s.trace->handle(), packet);
    seconds += cpu_seconds() - start;
  }
  return seconds;
}

double ceiling_ratio(LoadedScene& s, const RenderParams& p, uint32_t stride) {
  std::vector<RecordedPacket> recorded;
  TraceStats recording;
  recording.record = &recorded;
  render_blocks(s, p, stride, recording);
  double kernel_seconds = std::numeric_limits<double>::infinity();
  double raw_seconds = kernel_seconds;
  for (int round = 0; round < kCeilingRounds; ++round) {
    TraceStats plain;
    kernel_seconds = std::min(kernel_seconds, render_blocks(s, p, stride, plain));
    raw_seconds = std::min(raw_seconds, replay_seconds(s, recorded));
  }
  return raw_seconds / kernel_seconds;
}

void run_frame(benchmark::State& state, LoadedScene& s, Algorithm algorithm, uint32_t w, uint32_t h,
               uint32_t spp, uint32_t ceiling_stride) {
  const RenderParams p = frame_params(s.scene, w, h, algorithm, spp);
  TraceStats stats;
  double seconds = 0.0;
  for (auto _ : state) seconds += render_blocks(s, p, 1, stats);
  const double frames = static_cast<double>(state.iterations());
  state.counters["rays/s"] = static_cast<double>(stats.rays + stats.shadow_rays) / seconds;
  state.counters["camera_rays/s"] = double(w) * h * spp * frames / seconds;
  state.counters["shadow_share"] =
      static_cast<double>(stats.shadow_rays) / static_cast<double>(stats.rays + stats.shadow_rays);
  // Lanes in use per traced packet: paths end at different bounces.
  state.counters["occupancy"] =
      static_cast<double>(stats.rays + stats.shadow_rays) /
      (static_cast<double>(kPacketWidth) * static_cast<double>(stats.packets));
  state.counters["ceiling_ratio"] = ceiling_ratio(s, p, ceiling_stride);
}

void BM_WhittedFrame640x480(benchmark::State& state) {
  run_frame(state, scene_named("whitted"), Algorithm::kRayTracing, 640, 480, 1, 1);
}
void BM_PathTraceCornell320x240x64(benchmark::State& state) {
  run_frame(state, scene_named("cornell"), Algorithm::kPathTracing, 320, 240, 64, 8);
}
void BM_PathTraceGlossy320x240x64(benchmark::State& state) {
  run_frame(state, scene_named("glossy"), Algorithm::kPathTracing, 320, 240, 64, 8);
}
// A real model of production size: Sponza (66 k triangles, 11 textures, its
// own point light and camera) from ../shared/real3ds, where Embree's share
// of a frame is larger than in the 32- and 15 k-triangle test scenes.
void BM_PathTraceSponza320x240x16(benchmark::State& state) {
  const std::optional<std::filesystem::path> model =
      shared_data("real3ds/sponza-dabrovic/sponza.3ds");
  if (!model) {
    state.SkipWithError("../shared/real3ds/sponza-dabrovic/sponza.3ds is not here");
    for (auto _ : state) {
    }
    return;
  }
  run_frame(state, scene_at(*model, {}), Algorithm::kPathTracing, 320, 240, 16, 4);
}

// Primary rays alone: the camera packets of a 640x480 frame, closest hit only.
void BM_PrimaryPackets(benchmark::State& state) {
  LoadedScene& s = scene_named("whitted");
  const RenderParams p = frame_params(s.scene, 640, 480, Algorithm::kRayTracing, 1);
  const CameraRays camera(p.camera, p.width, p.height);
  const BlockGrid grid = block_grid(p);
  ScopedFlushDenormals flush;
  TraceStats stats;
  for (auto _ : state) {
    for (uint32_t b = 0; b < grid.block_count(); ++b) {
      const Block block = grid.block(b);
      std::vector<PixelSamples> work;
      for (uint32_t i = 0; i < block.pixel_count(); ++i) work.push_back({i, 0, 1});
      for_each_camera_packet(block, work, 0, camera, [&](const CameraPacket& c) {
        RayPacket packet;
        for (int lane = 0; lane < c.count; ++lane) packet.set(lane, c.origin, c.direction[lane]);
        packet.intersect(s.trace->handle(), true, stats);
        benchmark::DoNotOptimize(packet.hit(0));
      });
    }
  }
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(stats.rays), benchmark::Counter::kIsRate);
}

// What a path's random numbers cost: one camera sample's first draws
// (pixel, light point, lobe direction), stratified vs independent pcg32;
// the stratified ones in Burley's order (an adaptive frame's) or shuffled
// within runs of 16 (a fixed 64-spp frame's, render.h's sample_sequence).
template <class Sampler>
void BM_SampleDraws(benchmark::State& state) {
  uint32_t sample = 0;
  float sum = 0.0f;
  const auto sequence = [&] {
    if constexpr (std::is_same_v<Sampler, PixelSampler>) {
      return SampleSequence(1, static_cast<uint32_t>(state.range(0)));
    } else {
      return uint64_t{1};
    }
  }();
  for (auto _ : state) {
    Sampler sampler(sequence, sample & 255u, sample >> 8, sample);
    ++sample;
    for (int vertex = 0; vertex < 4; ++vertex) {
      const glm::vec2 a = sampler.uniform2();
      sum += a.x + a.y + sampler.uniform();
    }
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations() * 12);  // dimensions drawn
}
BENCHMARK_TEMPLATE(BM_SampleDraws, PixelSampler)->ArgName("run_bits")->Arg(0)->Arg(4);
BENCHMARK_TEMPLATE(BM_SampleDraws, SampleRng);

BENCHMARK(BM_PrimaryPackets)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WhittedFrame640x480)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PathTraceCornell320x240x64)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_PathTraceGlossy320x240x64)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_PathTraceSponza320x240x16)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace dtracer

BENCHMARK_MAIN();
