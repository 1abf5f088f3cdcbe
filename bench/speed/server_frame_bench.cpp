// The server's own work on each frame of a sequence, as Google Benchmark
// cases, on the blocks of a rendered Whitted 640x480 frame at 1 spp (the
// animation of docs/performance.md, 300 blocks, 921,600 radiances):
//   build/dtracer_server_frame_bench
// Times are the process's CPU time (the machine is shared).
#include <benchmark/benchmark.h>

#include "bench/speed/bench_scene.h"
#include "core/frame/frame_image.h"
#include "core/image/image_io.h"
#include "core/protocol/protocol.h"
#include "core/render/render.h"

namespace dtracer {
namespace {

struct WhittedFrame {
  RenderParams params;
  std::vector<protocol::Message> blocks;  // BLOCK messages as a client sends them
  FrameImage image{640, 480};
};

const WhittedFrame& whitted_frame() {
  static const WhittedFrame frame = [] {
    const bench::LoadedScene& s = bench::scene_named("whitted");
    WhittedFrame f;
    f.params = bench::frame_params(s.scene, 640, 480, Algorithm::kRayTracing, 1);
    const BlockGrid grid = block_grid(f.params);
    for (uint32_t b = 0; b < grid.block_count(); ++b) {
      const BlockRadiance pixels = render_block(s.scene, *s.trace, grid.block(b), f.params);
      f.image.set_block(grid.block(b), pixels);
      f.blocks.push_back(protocol::make_block({1, b, pixels.rgb, pixels.samples, pixels.variance}));
    }
    return f;
  }();
  return frame;
}

// What the server does with each BLOCK that arrives: parse and check it,
// then copy its pixels into the frame.
void BM_ParseAndAssembleWhitted640x480(benchmark::State& state) {
  const WhittedFrame& f = whitted_frame();
  const BlockGrid grid = block_grid(f.params);
  FrameImage image(f.params.width, f.params.height);
  for (auto _ : state) {
    for (const protocol::Message& m : f.blocks) {
      protocol::BlockResult r = protocol::parse_block(m, grid);
      image.set_block(grid.block(r.block),
                      BlockRadiance{std::move(r.rgb), std::move(r.samples), std::move(r.variance)});
    }
    benchmark::DoNotOptimize(image.rgb().data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(f.blocks.size()));
}

// The frame's conversion to a BMP's bytes (clamp, sRGB curve, 8 bits), once
// a frame on a sequence's writing thread.
void BM_DisplayRgb8Whitted640x480(benchmark::State& state) {
  const FrameImage& image = whitted_frame().image;
  for (auto _ : state) benchmark::DoNotOptimize(display_rgb8(image, 1.0f));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(image.rgb().size()));
}

BENCHMARK(BM_ParseAndAssembleWhitted640x480)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();
BENCHMARK(BM_DisplayRgb8Whitted640x480)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

}  // namespace
}  // namespace dtracer

BENCHMARK_MAIN();
