#include "core/render/surface.h"

#include <gtest/gtest.h>

#include <bit>

#include "core/render/face_table.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

// Two triangles, the second smooth, the first an area light's.
Scene two_triangles() {
  Scene scene;
  const uint32_t wall = test::add_material(scene, test::diffuse_material(glm::vec3(0.5f)));
  Material lamp = test::diffuse_material(glm::vec3(0.0f));
  lamp.name = "lamp";
  const uint32_t light = test::add_material(scene, lamp);
  test::add_triangle(scene, {0, 0, 0}, {4, 0, 0}, {0, 2, 0}, light);  // faces +z
  test::add_triangle(scene, {0, 0, 1}, {-8, 0, 1}, {0, 2, 1}, wall);  // faces -z
  scene.area_lights.push_back({"lamp", 10.0f, {0}});
  scene.face_smooth = {0, 1};
  scene.vertex_normals.assign(scene.vertices.size(), glm::vec3(0.0f, 0.0f, 1.0f));
  scene.vertex_normals[4] = glm::vec3(1.0f, 0.0f, 0.0f);  // b of the smooth face
  return scene;
}

TEST(FaceTable, RowsHoldEachFaceAtItsOffsets) {
  const Scene scene = two_triangles();
  const AreaLights lights(scene);
  const FaceTable table(scene, lights);
  const float* row = table.rows() + FaceTable::kRowFloats;
  EXPECT_EQ(row[FaceTable::kCorners + 3], -8.0f);  // b.x
  EXPECT_EQ(row[FaceTable::kNormal + 2], -1.0f);
  EXPECT_EQ(row[FaceTable::kOffset], kRelativeOffset * 8.0f);
  EXPECT_EQ(row[FaceTable::kSmooth], 1.0f);
  EXPECT_EQ(std::bit_cast<int32_t>(row[FaceTable::kMaterial]), 0);
  EXPECT_EQ(std::bit_cast<int32_t>(row[FaceTable::kLight]), -1);
  EXPECT_EQ(table.rows()[FaceTable::kSmooth], 0.0f);
  EXPECT_EQ(std::bit_cast<int32_t>(table.rows()[FaceTable::kMaterial]), 1);
  EXPECT_EQ(std::bit_cast<int32_t>(table.rows()[FaceTable::kLight]), 0);
  EXPECT_TRUE(table.any_smooth());
  ASSERT_NE(table.corner_rows(), nullptr);
  EXPECT_EQ(table.corner_rows()[FaceTable::kRowFloats + FaceTable::kCornerNormals + 3], 1.0f);
}

TEST(SurfaceHit, FlatFaceGivesThePointAndTheNormalTowardsTheRay) {
  const Scene scene = two_triangles();
  const AreaLights lights(scene);
  const FaceTable table(scene, lights);
  const SurfaceHit from_above = make_surface_hit(table, 0, 0.25f, 0.5f, {0.0f, 0.0f, -1.0f});
  EXPECT_EQ(from_above.point, glm::vec3(1.0f, 1.0f, 0.0f));
  EXPECT_TRUE(from_above.front_side);
  EXPECT_EQ(from_above.normal, glm::vec3(0.0f, 0.0f, 1.0f));
  EXPECT_EQ(from_above.offset, kRelativeOffset * 4.0f);
  const SurfaceHit from_below = make_surface_hit(table, 0, 0.25f, 0.5f, {0.0f, 0.0f, 1.0f});
  EXPECT_FALSE(from_below.front_side);
  EXPECT_EQ(from_below.side, glm::vec3(0.0f, 0.0f, -1.0f));
  EXPECT_EQ(from_below.normal, glm::vec3(0.0f, 0.0f, -1.0f));
}

// A smooth face shades with its corners' normals, interpolated and turned to
// the side the ray came from.
TEST(SurfaceHit, SmoothFaceInterpolatesItsCornersNormals) {
  const Scene scene = two_triangles();
  const AreaLights lights(scene);
  const FaceTable table(scene, lights);
  const SurfaceHit at_b = make_surface_hit(table, 1, 1.0f, 0.0f, {0.0f, 0.0f, 1.0f});
  EXPECT_EQ(at_b.geometric_normal, glm::vec3(0.0f, 0.0f, -1.0f));
  EXPECT_EQ(at_b.normal, glm::vec3(1.0f, 0.0f, 0.0f));
  const SurfaceHit halfway = make_surface_hit(table, 1, 0.5f, 0.0f, {0.0f, 0.0f, 1.0f});
  // (1, 0, 1) / sqrt(2), turned to the side the ray came from (-z).
  EXPECT_NEAR(halfway.normal.x, -std::sqrt(0.5f), 1e-6f);
  EXPECT_NEAR(halfway.normal.z, -std::sqrt(0.5f), 1e-6f);
}

}  // namespace
}  // namespace dtracer
