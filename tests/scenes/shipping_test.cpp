// What shipping a real scene costs: Sponza's 11 JPEG maps travel as their
// bytes, its payloads packed. Version 1 sent 29,344,039 bytes (the maps as
// 12-byte float texels were 25.4 MB of it); docs/performance.md, *Shipping
// the scene*, has the times on capped links.
#include <gtest/gtest.h>

#include "core/loader/scene_loader.h"
#include "core/protocol/scene_codec.h"
#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

TEST(Shipping, SponzaShipsInAFifthOfWhatFloatTexelsCost) {
  const std::optional<std::filesystem::path> model =
      shared_data("real3ds/sponza-dabrovic/sponza.3ds");
  if (!model) GTEST_SKIP() << "the shared data is absent";
  LoadReport report;
  const Scene scene = load_scene(*model, nullptr, report);
  ASSERT_EQ(scene.textures.size(), 11u);
  uint64_t texels = 0;
  for (const Texture& t : scene.textures) {
    EXPECT_TRUE(t.is_8bit()) << t.file;
    texels += uint64_t{t.width} * t.height;
  }
  const EncodedScene encoded = encode_scene(scene);
  EXPECT_LT(encoded.wire_bytes(), 29344039u / 5) << encoded.wire_bytes() << " bytes";
  EXPECT_LT(encoded.wire_bytes(), texels * 12 / 4) << "less than the float texels alone";
  // And what arrives is the scene, with its id.
  SceneDecoder decoder;
  for (const protocol::Message& m : encoded.messages) decoder.accept(m);
  const DecodedScene decoded = decoder.finish();
  EXPECT_EQ(decoded.id, encoded.id);
  ASSERT_EQ(decoded.scene.textures.size(), scene.textures.size());
  for (size_t i = 0; i < scene.textures.size(); ++i)
    EXPECT_EQ(decoded.scene.textures[i].srgb8, scene.textures[i].srgb8) << i;
  EXPECT_EQ(decoded.scene.vertices, scene.vertices);
}

}  // namespace
}  // namespace dtracer
