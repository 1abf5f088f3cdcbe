// Test helpers: a repo scene loaded with its config, and a frame rendered in
// this process block by block, the reference that networked frames must equal.
#pragma once

#include <filesystem>
#include <string>

#include "core/frame/frame_image.h"
#include "core/protocol/protocol.h"
#include "core/render/render.h"
#include "core/loader/scene_loader.h"

namespace dtracer::test {

// scenes/NAME/NAME.3ds with scenes/NAME/NAME.cfg.
inline Scene load_repo_scene(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(DTRACER_SOURCE_DIR) / "scenes" / name;
  const std::filesystem::path config = dir / (name + ".cfg");
  LoadReport report;
  return load_scene(dir / (name + ".3ds"), &config, report);
}

inline FrameImage render_locally(const Scene& scene, const RenderParams& p) {
  EmbreeDevice device;
  const TraceScene trace(device, scene);
  FrameImage image(p.width, p.height);
  const BlockGrid grid = block_grid(p);
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    image.set_block(grid.block(b), render_block(scene, trace, grid.block(b), p));
  }
  return image;
}

}  // namespace dtracer::test
