// Test helpers: a repo scene loaded with its config, and a frame rendered in
// this process by the clients' own session code, the reference that
// networked frames must equal.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "client/session/client_session.h"
#include "core/adaptive/adaptive.h"
#include "core/frame/frame_image.h"
#include "core/loader/scene_loader.h"
#include "core/protocol/protocol.h"

namespace dtracer::test {

// scenes/NAME/NAME.3ds with scenes/NAME/NAME.cfg.
inline Scene load_repo_scene(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(DTRACER_SOURCE_DIR) / "scenes" / name;
  const std::filesystem::path config = dir / (name + ".cfg");
  LoadReport report;
  return load_scene(dir / (name + ".3ds"), &config, report);
}

// A small path-traced frame, 96x64 in 16x16 blocks, seen from the scene's
// initial camera: the farm tests' frame.
inline RenderParams small_frame(const Scene& scene, uint32_t spp) {
  RenderParams p;
  p.width = 96;
  p.height = 64;
  p.block_width = p.block_height = 16;
  p.algorithm = Algorithm::kPathTracing;
  p.spp = spp;
  p.camera = initial_camera(scene, p.width, p.height);
  return p;
}

inline protocol::InitInfo init_info(const RenderParams& p) {
  return {p.width, p.height, p.block_width, p.block_height};
}

// Frame 0 of `session` as clients holding `shares` of its blocks render it
// (one run per share, in this thread, one after another), with the server's
// part played between them: once every run awaits its minima, MINIMA from
// all the PILOTs (block_minima, as the server computes them). No time limit.
inline FrameImage render_shares(ClientSession& session, const RenderParams& p,
                                const std::vector<std::vector<uint32_t>>& shares) {
  FrameImage image(p.width, p.height);
  const BlockGrid grid = block_grid(p);
  std::vector<double> metrics(grid.block_count(), 0.0);
  FrameSink sink;
  sink.block = [&](protocol::BlockResult r) {
    image.set_block(grid.block(r.block),
                    BlockRadiance{std::move(r.rgb), std::move(r.samples), std::move(r.variance)});
  };
  sink.pilot = [&](const protocol::PilotResult& pilot) { metrics[pilot.block] = pilot.metric; };
  std::vector<FrameRun> runs;
  runs.reserve(shares.size());
  for (const std::vector<uint32_t>& share : shares) {
    runs.push_back(session.start({0, p}, sink));
    runs.back().assign(share);
  }
  auto advance = [&](FrameRun& run) {
    FrameRun::Status status;
    do {
      status = run.step();
    } while (status == FrameRun::Status::kWorking);
    return status;
  };
  bool awaiting = false;
  for (FrameRun& run : runs)
    awaiting = advance(run) == FrameRun::Status::kAwaitingMinima || awaiting;
  if (awaiting) {
    const std::vector<uint32_t> minima = block_minima(metrics, p.spp);
    for (FrameRun& run : runs) {
      run.set_minima(minima);
      advance(run);
    }
  }
  return image;
}

// The frame as `client_count` clients render it, each an interleaved share.
inline FrameImage render_frame(ClientSession& session, const RenderParams& p,
                               uint32_t client_count = 1) {
  const BlockGrid grid = block_grid(p);
  std::vector<std::vector<uint32_t>> shares;
  for (uint32_t i = 0; i < client_count; ++i)
    shares.push_back(grid.interleaved_share(client_count, i));
  return render_shares(session, p, shares);
}

// The frame of `scene` in this process, one client.
inline FrameImage render_locally(const Scene& scene, const RenderParams& p) {
  EmbreeDevice device;
  ClientSession session(device, scene, init_info(p));
  return render_frame(session, p);
}

}  // namespace dtracer::test
