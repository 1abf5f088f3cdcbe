// The speed benchmarks' scenes, each loaded and given to Embree once per
// process, and the parameters of the frames they render (D = B = 5, the
// scene's own camera).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "core/frame/render_params.h"
#include "core/loader/scene_loader.h"
#include "core/render/trace_scene.h"

namespace dtracer::bench {

struct LoadedScene {
  Scene scene;
  EmbreeDevice device;
  std::unique_ptr<TraceScene> trace;
};

// A model and its config (none if `config` is empty), loaded once.
inline LoadedScene& scene_at(const std::filesystem::path& model,
                             const std::filesystem::path& config) {
  static std::map<std::filesystem::path, std::unique_ptr<LoadedScene>> cache;
  auto& slot = cache[model];
  if (!slot) {
    slot = std::make_unique<LoadedScene>();
    LoadReport report;
    slot->scene = load_scene(model, config.empty() ? nullptr : &config, report);
    slot->trace = std::make_unique<TraceScene>(slot->device, slot->scene);
  }
  return *slot;
}

// A scene of the repository's scenes/ (DTRACER_SOURCE_DIR/scenes/NAME/NAME.3ds and .cfg).
inline LoadedScene& scene_named(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(DTRACER_SOURCE_DIR) / "scenes" / name;
  return scene_at(dir / (name + ".3ds"), dir / (name + ".cfg"));
}

inline RenderParams frame_params(const Scene& scene, uint32_t w, uint32_t h, Algorithm algorithm,
                                 uint32_t spp) {
  RenderParams p;
  p.width = w;
  p.height = h;
  p.algorithm = algorithm;
  p.spp = spp;
  p.depth = 5;
  p.bounces = 5;
  p.camera = initial_camera(scene, w, h);
  return p;
}

}  // namespace dtracer::bench
