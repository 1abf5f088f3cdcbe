// Every real-world 3DS file in shared/real3ds (see its README.md): each loads
// and finalizes into a consistent scene, each file in bad/ is rejected with a
// message naming it, and spot checks of instancing, placement, smoothing,
// names, cameras, lights and assimp's warnings. Skips if the folder is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/loader/scene_loader.h"
#include "core/scene/scene_validate.h"
#include "core/util/error.h"
#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

#define REAL3DS_ROOT_OR_SKIP(root)                               \
  const std::optional<fs::path> root = shared_data("real3ds"); \
  if (!root) GTEST_SKIP() << "shared/real3ds not found"

bool is_model(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return extension == ".3ds" || path.filename() == "testFormatDetection";
}

std::vector<fs::path> models_in(const fs::path& dir, bool bad) {
  std::vector<fs::path> models;
  for (const fs::directory_entry& entry : fs::recursive_directory_iterator(dir)) {
    const bool in_bad = entry.path().parent_path().filename() == "bad";
    if (entry.is_regular_file() && is_model(entry.path()) && in_bad == bad) {
      models.push_back(entry.path());
    }
  }
  std::sort(models.begin(), models.end());
  return models;
}

// Triangles in the file (README.md's "tris"), times the copies its keyframer
// places: the loaded faces plus the degenerate ones dropped must add up.
const std::map<std::string, size_t>& expected_triangles() {
  static const std::map<std::string, size_t> table = {
      {"sponza-dabrovic/sponza.3ds", 66454},
      {"fit-renderer/vasili.3ds", 73905},
      {"fit-renderer/zla_scena.3ds", 17728},
      {"qtilluminarium/conference.3ds", 69047},
      {"qtilluminarium/cornellbox.3ds", 36},
      {"qtilluminarium/cube.3ds", 12},
      {"qtilluminarium/tpot.3ds", 2500},
      {"celestia/apollo.3ds", 69469},
      {"celestia/icosphere.3ds", 80},
      {"celestia/iss.3ds", 29718},
      {"lightsprint/Jessie_HD.3DS", 39788},
      {"lightsprint/koupelna4.3DS", 2614},
      {"lightsprint/woman-statue_HD.3DS", 44185},
      {"chess-mattclara/bishop.3ds", 19371},
      {"chess-mattclara/chessboard.3ds", 4206},
      {"chess-mattclara/king.3ds", 10880},
      {"chess-mattclara/knight.3ds", 7855},
      {"chess-mattclara/pawn.3ds", 9818},
      {"chess-mattclara/queen.3ds", 27198},
      {"chess-mattclara/rook.3ds", 12455},
      {"glmark2/asteroid-high.3ds", 48000},
      {"glmark2/asteroid-low.3ds", 480},
      {"glmark2/cat.3ds", 14348},
      {"glmark2/cube.3ds", 12},
      {"glmark2/horse.3ds", 7172},
      {"clanlib-dicewar/army_unit.3ds", 1041},
      {"assimp-nonbsd/Granate.3DS", 376},
      {"assimp-nonbsd/cart_wheel.3DS", 1400},
      {"assimp-nonbsd/jeep1.3ds", 2032},
      {"assimp-nonbsd/mar_rifle.3ds", 572},
      {"assimp-nonbsd/mp5_sil.3ds", 366},
      {"assimp-nonbsd/pyramob.3DS", 31460},
      {"assimp-bsd/CameraRollAnim.3ds", 12},
      {"assimp-bsd/CameraRollAnimWithChildObject.3ds", 24},
      {"assimp-bsd/RotatingCube.3DS", 12},
      {"assimp-bsd/TargetCameraAnim.3ds", 12},
      {"assimp-bsd/cube_with_diffuse_texture.3DS", 12},
      {"assimp-bsd/cube_with_specular_texture.3DS", 12},
      {"assimp-bsd/cubes_with_alpha.3DS", 60},
      {"assimp-bsd/fels.3ds", 768},
      {"assimp-bsd/test1.3ds", 108},
      {"assimp-bsd/testFormatDetection", 1368},
      {"online3dviewer/cube_four_instances.3ds", 12 * 4},
      {"online3dviewer/cube_instance_scale_rotation.3ds", 12 * 4},
      {"online3dviewer/cube_two_instances.3ds", 12 * 2},
      {"online3dviewer/cube_with_materials.3ds", 12},
      {"online3dviewer/cube_with_texture_transformations.3ds", 12},
  };
  return table;
}

size_t dropped_degenerate_faces(const LoadReport& report) {
  for (const std::string& warning : report.warnings) {
    const size_t at = warning.find(" degenerate faces");
    if (at == std::string::npos) continue;
    const size_t start = warning.rfind(' ', at - 1) + 1;
    return std::stoul(warning.substr(start, at - start));
  }
  return 0;
}

bool is_finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// What every loaded scene must satisfy, whatever the file.
void expect_consistent(const Scene& scene) {
  ASSERT_GT(scene.faces.size(), 0u);
  ASSERT_EQ(scene.face_normals.size(), scene.faces.size());
  ASSERT_EQ(scene.face_materials.size(), scene.faces.size());
  ASSERT_TRUE(scene.face_smooth.empty() || scene.face_smooth.size() == scene.faces.size());
  ASSERT_TRUE(scene.vertex_normals.empty() || scene.vertex_normals.size() == scene.vertices.size());
  ASSERT_TRUE(scene.texcoords.empty() || scene.texcoords.size() == scene.vertices.size());
  EXPECT_EQ(scene.face_smooth.empty(), scene.vertex_normals.empty());
  EXPECT_GE(scene.materials.size(), 1u);
  for (const glm::vec3& v : scene.vertices) ASSERT_TRUE(is_finite(v));
  for (size_t f = 0; f < scene.faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) ASSERT_LT(scene.faces[f][c], scene.vertices.size());
    ASSERT_NEAR(glm::length(scene.face_normals[f]), 1.0f, 1e-4f);
    ASSERT_LT(scene.face_materials[f], scene.materials.size());
    if (!scene.face_smooth.empty() && scene.face_smooth[f]) {
      for (int c = 0; c < 3; ++c) {
        ASSERT_NEAR(glm::length(scene.vertex_normals[scene.faces[f][c]]), 1.0f, 1e-4f);
      }
    }
  }
  // Objects are contiguous runs that cover every face once.
  uint32_t next_face = 0;
  for (const Object& object : scene.objects) {
    EXPECT_EQ(object.first_face, next_face) << object.name;
    EXPECT_GT(object.face_count, 0u) << object.name;
    next_face += object.face_count;
  }
  EXPECT_EQ(next_face, scene.faces.size());
}

TEST(Real3ds, EveryModelLoadsAndFinalizes) {
  REAL3DS_ROOT_OR_SKIP(root);
  const std::vector<fs::path> models = models_in(*root, false);
  EXPECT_GE(models.size(), expected_triangles().size());
  for (const fs::path& model : models) {
    SCOPED_TRACE(model.string());
    LoadReport report;
    Scene scene;
    try {
      scene = load_3ds(model, report);
      finalize_scene(scene, report);
    } catch (const InputError& error) {
      ADD_FAILURE() << error.what();
      continue;
    }
    expect_consistent(scene);
    const std::string relative = fs::relative(model, *root).generic_string();
    const auto expected = expected_triangles().find(relative);
    if (expected != expected_triangles().end()) {
      EXPECT_EQ(scene.faces.size() + dropped_degenerate_faces(report), expected->second);
    }
    // Every file's meshes could be matched with assimp's.
    for (const std::string& warning : report.warnings) {
      EXPECT_EQ(warning.find("could not match"), std::string::npos) << warning;
    }
  }
}

TEST(Real3ds, BadFilesThrowAnInputErrorNamingTheFileAndTheProblem) {
  REAL3DS_ROOT_OR_SKIP(root);
  const std::map<std::string, std::string> problems = {
      {"empty.3ds", "empty file (0 bytes)"},
      {"wrong.3ds", "Chunk is too large (it does not start with the 3DS main chunk"},
      {"pyramob_crlf_mangled.3DS",
       "its main chunk claims 693769 bytes but the file has 693758: the file is truncated, or a "
       "text-mode transfer changed its line endings"},
  };
  const std::vector<fs::path> bad = models_in(*root, true);
  EXPECT_EQ(bad.size(), problems.size());
  for (const fs::path& model : bad) {
    SCOPED_TRACE(model.string());
    LoadReport report;
    try {
      load_3ds(model, report);
      ADD_FAILURE() << "no InputError";
    } catch (const InputError& error) {
      const std::string message = error.what();
      EXPECT_EQ(message.rfind(model.string() + ": ", 0), 0u) << message;
      const auto problem = problems.find(model.filename().string());
      if (problem != problems.end()) {
        EXPECT_NE(message.find(problem->second), std::string::npos) << message;
      }
    }
  }
}

struct Box {
  glm::vec3 low{1e30f}, high{-1e30f};
};

Box bounds(const Scene& scene, const Object& object) {
  Box box;
  for (uint32_t f = object.first_face; f < object.first_face + object.face_count; ++f) {
    for (int c = 0; c < 3; ++c) {
      box.low = glm::min(box.low, scene.vertices[scene.faces[f][c]]);
      box.high = glm::max(box.high, scene.vertices[scene.faces[f][c]]);
    }
  }
  return box;
}

void expect_box(const Box& box, const glm::vec3& low, const glm::vec3& high, float tolerance) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(box.low[i], low[i], tolerance) << "axis " << i;
    EXPECT_NEAR(box.high[i], high[i], tolerance) << "axis " << i;
  }
}

Scene load_real(const fs::path& root, const std::string& relative, LoadReport& report) {
  Scene scene = load_3ds(root / relative, report);
  finalize_scene(scene, report);
  return scene;
}

Scene load_real(const fs::path& root, const std::string& relative) {
  LoadReport report;
  return load_real(root, relative, report);
}

bool any_warning_contains(const LoadReport& report, const std::string& part) {
  return std::any_of(report.warnings.begin(), report.warnings.end(),
                     [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

// The keyframer places copies of the one 8-vertex cube of the file, in the
// file's own +Z-up coordinates (assimp's Z-up -> Y-up root rotation undone).
TEST(Real3ds, KeyframerInstancesArePlacedCopiesInFileCoordinates) {
  REAL3DS_ROOT_OR_SKIP(root);
  Scene two = load_real(*root, "online3dviewer/cube_two_instances.3ds");
  ASSERT_EQ(two.faces.size(), 24u);
  ASSERT_EQ(two.objects.size(), 2u);
  expect_box(bounds(two, two.objects[0]), {0, 0, 0}, {1, 1, 1}, 1e-6f);
  expect_box(bounds(two, two.objects[1]), {2, 0, 0}, {3, 1, 1}, 1e-6f);
  for (const Object& object : two.objects) EXPECT_EQ(object.name, "cube");

  Scene four = load_real(*root, "online3dviewer/cube_four_instances.3ds");
  ASSERT_EQ(four.faces.size(), 48u);
  ASSERT_EQ(four.objects.size(), 4u);
  expect_box(bounds(four, four.objects[2]), {2, 2, 0}, {3, 3, 1}, 1e-6f);
  expect_box(bounds(four, four.objects[3]), {0, 2, 0}, {1, 3, 1}, 1e-6f);

  Scene turned = load_real(*root, "online3dviewer/cube_instance_scale_rotation.3ds");
  ASSERT_EQ(turned.objects.size(), 4u);
  expect_box(bounds(turned, turned.objects[1]), {2, 0, 0}, {3.2f, 1.2f, 1.2f}, 1e-5f);
  expect_box(bounds(turned, turned.objects[2]), {1.66741f, 1.66741f, -0.332591f},
             {3.33259f, 3.33259f, 1.33259f}, 1e-4f);
  // A turned copy keeps its faces facing out of the cube.
  for (const Object& object : turned.objects) {
    const Box box = bounds(turned, object);
    const glm::vec3 centre = 0.5f * (box.low + box.high);
    for (uint32_t f = object.first_face; f < object.first_face + object.face_count; ++f) {
      const glm::uvec3& corners = turned.faces[f];
      const glm::vec3 centroid =
          (turned.vertices[corners.x] + turned.vertices[corners.y] + turned.vertices[corners.z]) /
          3.0f;
      EXPECT_GT(glm::dot(turned.face_normals[f], centroid - centre), 0) << "face " << f;
    }
  }
}

// A static object stays where the file stores it even where assimp's
// keyframer reading moves it (tpot: zero-axis rotation key; bishop: pivots).
TEST(Real3ds, StaticObjectsStayWhereTheFileStoresThem) {
  REAL3DS_ROOT_OR_SKIP(root);
  LoadReport report;
  Scene tpot = load_real(*root, "qtilluminarium/tpot.3ds", report);
  ASSERT_EQ(tpot.objects.size(), 3u);
  EXPECT_EQ(tpot.objects[1].name, "Tappo");
  expect_box(bounds(tpot, tpot.objects[1]), {-229.6f, 0, -130.4f}, {229.6f, 0, 2.148f}, 0.05f);
  expect_box(bounds(tpot, tpot.objects[2]), {-229.6f, 20, -130.4f}, {229.6f, 20, 2.148f}, 0.05f);
  EXPECT_FALSE(any_warning_contains(report, "animated objects"));

  Scene bishop = load_real(*root, "chess-mattclara/bishop.3ds");
  ASSERT_EQ(bishop.objects.size(), 2u);
  EXPECT_EQ(bishop.objects[0].name, "bishopcruc");
  expect_box(bounds(bishop, bishop.objects[0]), {-311.1f, -72.25f, 7.911f},
             {-297.9f, -50.58f, 38.7f}, 0.05f);
}

TEST(Real3ds, AnimatedObjectsAreShownAtFrameZeroWithAWarning) {
  REAL3DS_ROOT_OR_SKIP(root);
  LoadReport report;
  load_real(*root, "assimp-bsd/RotatingCube.3DS", report);
  EXPECT_TRUE(any_warning_contains(report, "1 animated objects are shown as at frame 0"));
}

TEST(Real3ds, SmoothingGroupsDecideFlatOrSmooth) {
  REAL3DS_ROOT_OR_SKIP(root);
  const auto smooth_faces = [](const Scene& scene) {
    return std::count(scene.face_smooth.begin(), scene.face_smooth.end(), 1);
  };
  Scene bishop = load_real(*root, "chess-mattclara/bishop.3ds");
  EXPECT_EQ(smooth_faces(bishop), static_cast<long>(bishop.faces.size()));
  // No smoothing lists: all flat, nothing per vertex.
  Scene fels = load_real(*root, "assimp-bsd/fels.3ds");
  EXPECT_TRUE(fels.face_smooth.empty());
  EXPECT_TRUE(fels.vertex_normals.empty());
  // Version 2 layout, smoothing list beside the face list: all but 132 faces.
  Scene apollo = load_real(*root, "celestia/apollo.3ds");
  EXPECT_EQ(smooth_faces(apollo), 69336);
  // The extruded side is smooth, the two lids flat.
  Scene tpot = load_real(*root, "qtilluminarium/tpot.3ds");
  EXPECT_EQ(smooth_faces(tpot), 1256);
}

TEST(Real3ds, NamesAreKeptWithTrailingSpacesTrimmed) {
  REAL3DS_ROOT_OR_SKIP(root);
  Scene apollo = load_real(*root, "celestia/apollo.3ds");
  EXPECT_EQ(apollo.objects.size(), 41u);
  EXPECT_EQ(std::count_if(apollo.objects.begin(), apollo.objects.end(),
                          [](const Object& o) { return o.name == "COMMANDMOD"; }),
            8);
  EXPECT_TRUE(std::any_of(apollo.objects.begin(), apollo.objects.end(),
                          [](const Object& o) { return o.name == "LEMCHROME"; }));
  for (const Object& object : apollo.objects) EXPECT_NE(object.name.back(), ' ');
  EXPECT_EQ(apollo.materials.size(), 41u);
}

TEST(Real3ds, CamerasAndLights) {
  REAL3DS_ROOT_OR_SKIP(root);
  LoadReport report;
  Scene sponza = load_real(*root, "sponza-dabrovic/sponza.3ds", report);
  ASSERT_EQ(sponza.cameras.size(), 1u);
  const Camera& camera = sponza.cameras[0];
  EXPECT_EQ(camera.name, "Camera01");
  EXPECT_NEAR(camera.position.x, 0.150078f, 1e-5f);
  EXPECT_NEAR(camera.position.z, 1.557617f, 1e-5f);
  EXPECT_NEAR(camera.target.x, -1.742025f, 1e-5f);
  EXPECT_NEAR(camera.target.z, 2.722960f, 1e-5f);
  EXPECT_EQ(camera.fov_axis, FovAxis::kHorizontal);
  EXPECT_NEAR(camera.fov_degrees, 2 * std::atan(18.0 / 24.071850) * 180 / M_PI, 1e-3);
  EXPECT_EQ(sponza.active_camera, 0);
  ASSERT_EQ(sponza.lights.size(), 1u);
  EXPECT_EQ(sponza.lights[0].name, "Sun01");
  EXPECT_NEAR(sponza.lights[0].position.z, 56.103031f, 1e-4f);
  EXPECT_TRUE(any_warning_contains(report, "assimp error: 3DS: Skipping FOV animation track"));

  EXPECT_EQ(load_real(*root, "lightsprint/koupelna4.3DS").lights.size(), 3u);
  LoadReport jessie_report;
  Scene jessie = load_real(*root, "lightsprint/Jessie_HD.3DS", jessie_report);
  EXPECT_EQ(jessie.lights.size(), 2u);
  EXPECT_TRUE(any_warning_contains(jessie_report, "light 'Jessie Key' left out"));
}

TEST(Real3ds, AssimpWarningsAreSurfacedWithTheFileName) {
  REAL3DS_ROOT_OR_SKIP(root);
  LoadReport report;
  load_real(*root, "glmark2/cat.3ds", report);
  EXPECT_TRUE(any_warning_contains(
      report, (*root / "glmark2/cat.3ds").string() + ": assimp warning: No hierarchy information"));
}

TEST(Real3ds, ContentNotTheNamePicksTheFormat) {
  REAL3DS_ROOT_OR_SKIP(root);
  LoadReport report;
  Scene scene = load_real(*root, "assimp-bsd/testFormatDetection", report);
  EXPECT_EQ(scene.faces.size() + dropped_degenerate_faces(report), 1368u);
}

TEST(Real3ds, TextureNamesAreKept) {
  REAL3DS_ROOT_OR_SKIP(root);
  Scene scene = load_real(*root, "lightsprint/koupelna4.3DS");
  EXPECT_TRUE(std::any_of(scene.materials.begin(), scene.materials.end(),
                          [](const Material& m) { return m.texture_file == "PODLAHA.JPG"; }));
  EXPECT_EQ(scene.texcoords.size(), scene.vertices.size());
}

}  // namespace
}  // namespace dtracer
