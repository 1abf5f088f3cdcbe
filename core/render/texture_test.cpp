#include "core/render/texture.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/loader/texture_loader.h"
#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

Texture two_by_two() {
  // Top row: red, green; bottom row: blue, white.
  Texture t;
  t.width = t.height = 2;
  t.rgb = {1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1};
  return t;
}

TEST(Texture, TexelCentresReturnTexelsWithVUp) {
  const Texture t = two_by_two();
  EXPECT_EQ(sample_texture(t, {0.25f, 0.75f}), glm::vec3(1, 0, 0));  // top left
  EXPECT_EQ(sample_texture(t, {0.75f, 0.75f}), glm::vec3(0, 1, 0));
  EXPECT_EQ(sample_texture(t, {0.25f, 0.25f}), glm::vec3(0, 0, 1));  // bottom left
  EXPECT_EQ(sample_texture(t, {0.75f, 0.25f}), glm::vec3(1, 1, 1));
}

TEST(Texture, InterpolatesBilinearlyAndRepeats) {
  const Texture t = two_by_two();
  const glm::vec3 centre = sample_texture(t, {0.5f, 0.5f});
  EXPECT_NEAR(centre.x, 0.5f, 1e-6f);
  EXPECT_NEAR(centre.y, 0.5f, 1e-6f);
  EXPECT_NEAR(centre.z, 0.5f, 1e-6f);
  const glm::vec3 wrapped = sample_texture(t, {1.25f, -0.25f});  // = (0.25, 0.75)
  EXPECT_NEAR(wrapped.x, 1.0f, 1e-6f);
  EXPECT_NEAR(wrapped.y, 0.0f, 1e-6f);
  EXPECT_EQ(sample_texture(t, {NAN, 0.5f}), glm::vec3(1.0f));  // never NaN into kd
}

TEST(TextureLoader, FindsFilesIgnoringCaseAndDosPaths) {
  const auto dir = std::filesystem::temp_directory_path() / "dtracer_texture_case";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "KAMEN.jpg") << "x";
  EXPECT_EQ(find_file_ignoring_case(dir, "KAMEN.JPG"), dir / "KAMEN.jpg");
  EXPECT_EQ(find_file_ignoring_case(dir, "C:\\maps\\kamen.jpg"), dir / "KAMEN.jpg");
  EXPECT_EQ(find_file_ignoring_case(dir, "other.jpg"), std::nullopt);
  std::filesystem::remove_all(dir);
}

TEST(TextureLoader, MissingMapIsAWarningAndTheMaterialStaysPlain) {
  Scene scene;
  Material m;
  m.name = "stone";
  m.texture_file = "nowhere.png";
  scene.materials.push_back(m);
  scene.texcoords = {glm::vec2(0.0f)};
  LoadReport report;
  load_textures(scene, std::filesystem::temp_directory_path(), report);
  EXPECT_EQ(scene.materials[0].texture, -1);
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_NE(report.warnings[0].find("nowhere.png"), std::string::npos);
  EXPECT_TRUE(scene.texcoords.empty());  // nothing looks them up
}

TEST(TextureLoader, LoadsRealMapsWithCaseMismatchAsLinear) {
  const std::optional<std::filesystem::path> dir = shared_data("real3ds/assimp-bsd");
  if (!dir) GTEST_SKIP() << "the shared data is absent";
  Scene scene;
  Material a, b;
  a.texture_file = "image1.JPG";  // on disk: IMAGE1.jpg
  b.texture_file = "IMAGE1.jpg";
  scene.materials = {a, b};
  LoadReport report;
  load_textures(scene, *dir, report);
  ASSERT_TRUE(report.warnings.empty()) << report.warnings[0];
  ASSERT_EQ(scene.textures.size(), 2u);  // two spellings, looked up once each
  EXPECT_EQ(scene.materials[0].texture, 0);
  const Texture& t = scene.textures[0];
  EXPECT_GT(t.width, 0u);
  EXPECT_EQ(t.rgb.size(), size_t{t.width} * t.height * 3);
  for (float v : t.rgb) ASSERT_TRUE(v >= 0.0f && v <= 1.0f);
}

}  // namespace
}  // namespace dtracer
