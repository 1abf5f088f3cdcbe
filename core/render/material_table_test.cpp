#include "core/render/material_table.h"

#include <gtest/gtest.h>

#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

// Each material's row holds its parameters at the offsets the kernel gathers.
TEST(MaterialTable, RowsHoldEachMaterialAtItsOffsets) {
  Scene scene;
  test::add_material(scene, test::diffuse_material(glm::vec3(0.1f, 0.2f, 0.3f)));
  Material glass;
  glass.diffuse = glm::vec3(0.0f);
  glass.specular = glm::vec3(0.4f, 0.5f, 0.6f);
  glass.exponent = 20.0f;
  glass.reflection = 0.1f;
  glass.refraction = 0.8f;
  glass.ior = 1.5f;
  glass.texture = 3;
  test::add_material(scene, glass);
  const MaterialTable table(scene);
  const float* row = table.rows() + MaterialTable::kRowFloats;
  EXPECT_EQ(table.rows()[MaterialTable::kDiffuse + 2], 0.3f);
  EXPECT_EQ(table.rows()[MaterialTable::kTexture], -1.0f);
  EXPECT_EQ(row[MaterialTable::kSpecular + 1], 0.5f);
  EXPECT_EQ(row[MaterialTable::kExponent], 20.0f);
  EXPECT_EQ(row[MaterialTable::kReflection], 0.1f);
  EXPECT_EQ(row[MaterialTable::kRefraction], 0.8f);
  EXPECT_EQ(row[MaterialTable::kIor], 1.5f);
  EXPECT_EQ(row[MaterialTable::kTexture], 3.0f);
  EXPECT_TRUE(table.any_refractive());
  EXPECT_TRUE(table.any_textured());
}

// A scene without glass or textures gathers neither.
TEST(MaterialTable, PlainMaterialsNeedNoRefractionOrTexture) {
  Scene scene;
  test::add_material(scene, test::diffuse_material(glm::vec3(0.5f)));
  const MaterialTable table(scene);
  EXPECT_FALSE(table.any_refractive());
  EXPECT_FALSE(table.any_textured());
}

}  // namespace
}  // namespace dtracer
