#include "core/render/texture.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "core/loader/texture_loader.h"
#include "core/util/srgb.h"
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

TEST(TextureLoader, LoadsRealMapsWithCaseMismatchAsTheirBytes) {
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
  ASSERT_TRUE(t.is_8bit()) << "a JPEG is 8-bit: its bytes are kept";
  EXPECT_EQ(t.srgb8.size(), size_t{t.width} * t.height * 3);
  EXPECT_TRUE(t.rgb.empty());
}

// An 8-bit map kept as bytes renders bit for bit as the float path did:
// OpenImageIO's byte-to-float conversion, then srgb_decode.
TEST(TextureLoader, EightBitTexelsDecodeExactlyAsTheFloatPathDid) {
  const std::optional<std::filesystem::path> dir = shared_data("real3ds/sponza-dabrovic");
  if (!dir) GTEST_SKIP() << "the shared data is absent";
  const std::filesystem::path map = *dir / "KAMEN.jpg";
  Scene scene;
  Material m;
  m.texture_file = map.filename().string();
  scene.materials = {m};
  LoadReport report;
  load_textures(scene, *dir, report);
  ASSERT_EQ(scene.textures.size(), 1u);
  const Texture& t = scene.textures[0];
  auto in = OIIO::ImageInput::open(map.string());
  ASSERT_TRUE(in);
  ASSERT_EQ(in->spec().nchannels, 3);
  std::vector<float> floats(t.srgb8.size());
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, floats.data()));
  for (size_t i = 0; i < floats.size(); ++i)
    ASSERT_EQ(kSrgb8ToLinear[t.srgb8[i]], srgb_decode(std::clamp(floats[i], 0.0f, 1.0f))) << i;
  // And every code, as OpenImageIO converts a byte.
  for (int code = 0; code < 256; ++code) {
    const unsigned char byte = static_cast<unsigned char>(code);
    float converted = 0;
    ASSERT_TRUE(OIIO::convert_pixel_values(OIIO::TypeDesc::UINT8, &byte, OIIO::TypeDesc::FLOAT,
                                           &converted, 1));
    EXPECT_EQ(kSrgb8ToLinear[code], srgb_decode(converted)) << code;
  }
}

// A map of more than 8 bits per channel is not crushed to bytes: it stays
// linear floats, and travels as f32.
TEST(TextureLoader, SixteenBitMapsKeepTheirPrecision) {
  const auto dir = std::filesystem::temp_directory_path() / "dtracer_texture_16bit";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "deep.tif";
  {
    auto out = OIIO::ImageOutput::create(file.string());
    ASSERT_TRUE(out);
    const OIIO::ImageSpec spec(2, 1, 3, OIIO::TypeDesc::UINT16);
    ASSERT_TRUE(out->open(file.string(), spec));
    const uint16_t pixels[6] = {0, 1, 257, 32768, 65534, 65535};
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT16, pixels));
    out->close();
  }
  Scene scene;
  Material m;
  m.texture_file = "deep.tif";
  scene.materials = {m};
  LoadReport report;
  load_textures(scene, dir, report);
  ASSERT_EQ(scene.textures.size(), 1u) << (report.warnings.empty() ? "" : report.warnings[0]);
  const Texture& t = scene.textures[0];
  EXPECT_FALSE(t.is_8bit());
  ASSERT_EQ(t.rgb.size(), 6u);
  EXPECT_GT(t.rgb[1], 0.0f) << "1/65535 survives; as a byte it would be 0";
  EXPECT_LT(t.rgb[1], t.rgb[2]);
  EXPECT_LT(t.rgb[4], 1.0f);
  std::filesystem::remove_all(dir);
}

TEST(Texture, EightBitAndFloatTexturesSampleAlike) {
  Texture bytes;
  bytes.width = bytes.height = 2;
  bytes.srgb8 = {255, 0, 0, 0, 255, 0, 0, 0, 255, 188, 188, 188};
  Texture floats = bytes;
  floats.srgb8.clear();
  for (uint8_t b : bytes.srgb8) floats.rgb.push_back(srgb_decode(b * (1.0f / 255.0f)));
  for (const glm::vec2 uv : {glm::vec2(0.25f, 0.75f), glm::vec2(0.5f, 0.5f), glm::vec2(0.9f, 0.1f)})
    EXPECT_EQ(sample_texture(bytes, uv), sample_texture(floats, uv));
  EXPECT_NEAR(sample_texture(bytes, {0.75f, 0.25f}).x, 0.5029f, 1e-4f);  // code 188
}

}  // namespace
}  // namespace dtracer
