// Every real-world model in shared/real3ds loads (textures included), goes
// through the wire format, and renders with both algorithms without a NaN.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/loader/scene_loader.h"
#include "core/protocol/scene_codec.h"
#include "tests/support/shared_data.h"
#include "tests/support/test_render.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> real_models() {
  std::vector<fs::path> models;
  const std::optional<fs::path> root = shared_data("real3ds");
  if (!root) return models;
  for (const auto& entry : fs::recursive_directory_iterator(*root)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    const bool model = ext == ".3ds" || entry.path().filename() == "testFormatDetection";
    if (entry.is_regular_file() && model && entry.path().parent_path().filename() != "bad") {
      models.push_back(entry.path());
    }
  }
  std::sort(models.begin(), models.end());
  return models;
}

Scene through_the_wire(const Scene& scene) {
  SceneDecoder decoder;
  for (const protocol::Message& m : encode_scene(scene).messages) decoder.accept(m);
  return decoder.finish().scene;
}

TEST(Real3ds, EveryModelRendersWithBothAlgorithms) {
  const std::vector<fs::path> models = real_models();
  if (models.empty()) GTEST_SKIP() << "../shared/real3ds is absent";
  EmbreeDevice device;
  size_t textured = 0;
  for (const fs::path& path : models) {
    SCOPED_TRACE(path.string());
    LoadReport report;
    const Scene loaded = load_scene(path, nullptr, report);
    textured += loaded.textures.empty() ? 0 : 1;
    Scene scene = through_the_wire(loaded);
    RenderParams p;
    p.width = 24;
    p.height = 18;
    p.block_width = p.block_height = 8;
    p.spp = 2;
    p.camera = initial_camera(loaded, p.width, p.height);
    // The default camera frames the model from outside, where the file's own
    // lights (koupelna4's are inside a room) may not reach: add one at the eye.
    scene.lights.push_back({"eye", p.camera.position, glm::vec3(1e6f)});
    ClientSession session(device, std::move(scene), test::init_info(p));
    for (const Algorithm algorithm : {Algorithm::kRayTracing, Algorithm::kPathTracing}) {
      p.algorithm = algorithm;
      size_t non_finite = 0, lit = 0;
      const FrameImage image = test::render_frame(session, p);
      for (float v : image.rgb()) {
        non_finite += std::isfinite(v) ? 0 : 1;
        lit += v > 0.0f ? 1 : 0;
      }
      EXPECT_EQ(non_finite, 0u);
      EXPECT_GT(lit, 0u) << "the model is not in view or not lit";
    }
  }
  EXPECT_GE(textured, 5u);  // sponza, koupelna4, army_unit, jeep1, assimp cubes...
}

}  // namespace
}  // namespace dtracer
