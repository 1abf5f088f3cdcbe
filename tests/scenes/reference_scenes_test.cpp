// The shared scenes rendered end to end against numbers their READMEs derive
// in closed form (SCENE-CONVENTIONS.md is the contract they are built on).
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "core/frame/frame_image.h"
#include "core/loader/scene_loader.h"
#include "core/render/render.h"
#include "tests/support/test_render.h"

namespace dtracer {
namespace {

using test::load_repo_scene;
using test::render_locally;

// Mean radiance over the pixels that see only the wall: those where no
// camera sample hit the emitting cap, i.e. black at B = 0 (same seed, so the
// same camera samples).
double mean_wall_radiance(const Scene& scene, const RenderParams& p) {
  RenderParams emitters_only = p;
  emitters_only.bounces = 0;
  const FrameImage cap = render_locally(scene, emitters_only);
  const FrameImage image = render_locally(scene, p);
  double sum = 0.0;
  size_t count = 0;
  for (size_t i = 0; i < image.rgb().size(); i += 3) {
    if (cap.rgb()[i] != 0.0f) continue;
    sum += image.rgb()[i];
    ++count;
  }
  EXPECT_GT(count, image.rgb().size() / 3 / 2);
  return sum / static_cast<double>(count);
}

RenderParams furnace_params(const Scene& scene, uint32_t bounces, uint32_t spp) {
  RenderParams p;
  p.algorithm = Algorithm::kPathTracing;
  p.bounces = bounces;
  p.spp = spp;
  p.camera = initial_camera(scene, p.width, p.height);
  return p;
}

// furnace/README.txt: at B = 1 the exact wall radiance (Lambert's polygon
// formula over this view) has mean 0.204.
TEST(ReferenceScenes, FurnaceDirectLightingMatchesLambertsFormula) {
  const Scene scene = load_repo_scene("furnace");
  for (const auto& [name, roulette] : kRouletteNames) {
    RenderParams p = furnace_params(scene, 1, 8);
    p.roulette = roulette;
    const double mean = mean_wall_radiance(scene, p);
    EXPECT_NEAR(mean, 0.204, 0.01 * 0.204) << name;
    std::cout << "furnace B=1 wall mean " << mean << " (roulette " << name << ")\n";
  }
}

// At B = 5 the smooth-sphere series gives 0.587 (the README's wall formula);
// the facets and the jagged cap edge keep it approximate to about 1%.
TEST(ReferenceScenes, FurnaceFiveBouncesMatchTheSphereSeries) {
  const Scene scene = load_repo_scene("furnace");
  for (const auto& [name, roulette] : kRouletteNames) {
    RenderParams p = furnace_params(scene, 5, 8);
    p.roulette = roulette;
    const double mean = mean_wall_radiance(scene, p);
    EXPECT_NEAR(mean, 0.587, 0.01 * 0.587) << name;
    std::cout << "furnace B=5 wall mean " << mean << " (roulette " << name << ")\n";
  }
}

}  // namespace
}  // namespace dtracer
