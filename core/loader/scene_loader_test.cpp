#include "core/loader/scene_loader.h"
#include "core/scene/scene_validate.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/DefaultLogger.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/loader/scene_config.h"
#include "core/util/error.h"
#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// A small 3DS writer, so that the loader can be tested on files whose every
// chunk is known.

class Chunk {
 public:
  explicit Chunk(uint16_t id) : id_(id) {}
  Chunk& u16(uint16_t v) { return raw(&v, 2); }
  Chunk& u32(uint32_t v) { return raw(&v, 4); }
  Chunk& f32(float v) { return raw(&v, 4); }
  Chunk& vec3(const glm::vec3& v) { return f32(v.x).f32(v.y).f32(v.z); }
  Chunk& text(const std::string& s) { return raw(s.c_str(), s.size() + 1); }
  Chunk& add(const Chunk& child) {
    body_ += child.bytes();
    return *this;
  }
  std::string bytes() const {
    Chunk header(0);
    header.u16(id_).u32(static_cast<uint32_t>(body_.size() + 6));
    return header.body_ + body_;
  }

 private:
  Chunk& raw(const void* data, size_t size) {  // little-endian host
    body_.append(static_cast<const char*>(data), size);
    return *this;
  }
  uint16_t id_;
  std::string body_;
};

Chunk rgb(const glm::vec3& c) {
  return std::move(Chunk(0x0010).vec3(c));
}
Chunk percent(uint16_t p) {
  return std::move(Chunk(0x0030).u16(p));
}

struct TestMaterial {
  std::string name;
  glm::vec3 diffuse{0.5f};
  glm::vec3 specular{0.0f};
  std::optional<uint16_t> glossiness, strength;
  std::string texture;
};

TestMaterial plain_material(const std::string& name, const glm::vec3& diffuse = glm::vec3(0.5f)) {
  TestMaterial material;
  material.name = name;
  material.diffuse = diffuse;
  return material;
}

Chunk material_chunk(const TestMaterial& m) {
  Chunk chunk(0xAFFF);
  chunk.add(Chunk(0xA000).text(m.name));
  chunk.add(Chunk(0xA020).add(rgb(m.diffuse)));
  chunk.add(Chunk(0xA030).add(rgb(m.specular)));
  if (m.glossiness) chunk.add(Chunk(0xA040).add(percent(*m.glossiness)));
  if (m.strength) chunk.add(Chunk(0xA041).add(percent(*m.strength)));
  if (!m.texture.empty()) chunk.add(Chunk(0xA200).add(Chunk(0xA300).text(m.texture)));
  return chunk;
}

struct TestMesh {
  std::string name;
  std::vector<glm::vec3> vertices;
  std::vector<glm::uvec3> faces;
  std::vector<std::pair<std::string, std::vector<uint16_t>>> face_materials;
  std::vector<uint32_t> smoothing;          // empty: no smoothing chunk
  bool smoothing_beside_face_list = false;  // the 3DS version 2 layout
  std::vector<glm::vec2> uvs;
};

Chunk mesh_chunk(const TestMesh& mesh) {
  Chunk vertices(0x4110);
  vertices.u16(static_cast<uint16_t>(mesh.vertices.size()));
  for (const glm::vec3& v : mesh.vertices) vertices.vec3(v);
  Chunk faces(0x4120);
  faces.u16(static_cast<uint16_t>(mesh.faces.size()));
  for (const glm::uvec3& f : mesh.faces) faces.u16(f.x).u16(f.y).u16(f.z).u16(7);
  for (const auto& [material, list] : mesh.face_materials) {
    Chunk chunk(0x4130);
    chunk.text(material).u16(static_cast<uint16_t>(list.size()));
    for (uint16_t face : list) chunk.u16(face);
    faces.add(chunk);
  }
  Chunk smoothing(0x4150);
  for (uint32_t group : mesh.smoothing) smoothing.u32(group);
  if (!mesh.smoothing.empty() && !mesh.smoothing_beside_face_list) faces.add(smoothing);
  Chunk trimesh(0x4100);
  trimesh.add(vertices);
  if (!mesh.uvs.empty()) {
    Chunk uvs(0x4140);
    uvs.u16(static_cast<uint16_t>(mesh.uvs.size()));
    for (const glm::vec2& uv : mesh.uvs) uvs.f32(uv.x).f32(uv.y);
    trimesh.add(uvs);
  }
  trimesh.add(faces);
  if (!mesh.smoothing.empty() && mesh.smoothing_beside_face_list) trimesh.add(smoothing);
  return std::move(Chunk(0x4000).text(mesh.name).add(trimesh));
}

Chunk camera_chunk(const std::string& name, const glm::vec3& position, const glm::vec3& target,
                   float roll, float lens) {
  return std::move(
      Chunk(0x4000).text(name).add(Chunk(0x4700).vec3(position).vec3(target).f32(roll).f32(lens)));
}

Chunk light_chunk(const std::string& name, const glm::vec3& position, const glm::vec3& colour,
                  float multiplier, bool spot = false) {
  Chunk light(0x4600);
  light.vec3(position).add(rgb(colour)).add(Chunk(0x465B).f32(multiplier));
  if (spot) light.add(Chunk(0x4610).vec3(position + glm::vec3(0, 0, -1)).f32(30).f32(40));
  return std::move(Chunk(0x4000).text(name).add(light));
}

std::string file_3ds(const std::vector<TestMaterial>& materials,
                     const std::vector<TestMesh>& meshes,
                     const std::vector<Chunk>& other_objects = {}) {
  Chunk editor(0x3D3D);
  editor.add(Chunk(0x3D3E).u32(3));
  for (const TestMaterial& m : materials) editor.add(material_chunk(m));
  for (const TestMesh& m : meshes) editor.add(mesh_chunk(m));
  for (const Chunk& c : other_objects) editor.add(c);
  return Chunk(0x4D4D).add(Chunk(0x0002).u32(3)).add(editor).bytes();
}

fs::path write_temp(const std::string& name, const std::string& bytes) {
  const fs::path path = fs::path(::testing::TempDir()) / (std::to_string(::getpid()) + "_" + name);
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// A unit right triangle in the plane z = height, normal +Z, offset along x.
TestMesh flat_pair(const std::string& name, float x) {
  TestMesh mesh;
  mesh.name = name;
  mesh.vertices = {{x, 0, 0}, {x + 1, 0, 0}, {x, 1, 0}, {x + 1, 1, 0}};
  mesh.faces = {{0, 1, 2}, {1, 3, 2}};
  return mesh;
}

// Two triangles folded 90 degrees along the edge v0-v1: normals +Z and +Y.
TestMesh folded_pair(const std::string& name, uint32_t group_a, uint32_t group_b) {
  TestMesh mesh;
  mesh.name = name;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.faces = {{0, 1, 2}, {1, 0, 3}};
  mesh.smoothing = {group_a, group_b};
  return mesh;
}

Scene load(const std::string& name, const std::string& bytes, LoadReport& report) {
  const fs::path path = write_temp(name, bytes);
  Scene scene = load_3ds(path, report);
  fs::remove(path);
  return scene;
}

Scene load(const std::string& name, const std::string& bytes) {
  LoadReport report;
  return load(name, bytes, report);
}

std::string load_error(const std::string& name, const std::string& bytes, fs::path* path_out) {
  const fs::path path = write_temp(name, bytes);
  if (path_out) *path_out = path;
  LoadReport report;
  std::string message = "(no InputError)";
  try {
    load_3ds(path, report);
  } catch (const InputError& error) {
    message = error.what();
  }
  fs::remove(path);
  return message;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

bool any_warning_contains(const LoadReport& report, const std::string& part) {
  return std::any_of(report.warnings.begin(), report.warnings.end(),
                     [&](const std::string& w) { return contains(w, part); });
}

glm::vec3 centroid(const Scene& scene, uint32_t face) {
  const glm::uvec3& f = scene.faces[face];
  return (scene.vertices[f.x] + scene.vertices[f.y] + scene.vertices[f.z]) / 3.0f;
}

float face_area(const Scene& scene, uint32_t face) {
  const glm::uvec3& f = scene.faces[face];
  const glm::vec3& a = scene.vertices[f.x];
  return 0.5f * glm::length(glm::cross(scene.vertices[f.y] - a, scene.vertices[f.z] - a));
}

void expect_near(const glm::vec3& actual, const glm::vec3& expected, float tolerance) {
  EXPECT_NEAR(actual.x, expected.x, tolerance);
  EXPECT_NEAR(actual.y, expected.y, tolerance);
  EXPECT_NEAR(actual.z, expected.z, tolerance);
}

// ---------------------------------------------------------------------------
// Synthetic files.

TEST(Load3ds, FlatFileCarriesNoVertexNormals) {
  const Scene scene = load("flat.3ds", file_3ds({}, {flat_pair("a", 0)}));
  ASSERT_EQ(scene.faces.size(), 2u);
  EXPECT_TRUE(scene.vertex_normals.empty());
  EXPECT_TRUE(scene.face_smooth.empty());
  EXPECT_TRUE(scene.texcoords.empty());
  EXPECT_EQ(scene.vertices.size(), 4u);  // corners shared within the object
  for (const glm::vec3& n : scene.face_normals) expect_near(n, {0, 0, 1}, 1e-6f);
}

TEST(Load3ds, SmoothingGroupZeroIsFlatEvenWhereAssimpWouldSmooth) {
  const Scene scene = load("group0.3ds", file_3ds({}, {folded_pair("fold", 0, 0)}));
  EXPECT_TRUE(scene.face_smooth.empty());
  expect_near(scene.face_normals[0], {0, 0, 1}, 1e-6f);
  expect_near(scene.face_normals[1], {0, 1, 0}, 1e-6f);
}

TEST(Load3ds, FacesOfOneGroupShareVertexNormals) {
  const Scene scene = load("group1.3ds", file_3ds({}, {folded_pair("fold", 1, 1)}));
  ASSERT_EQ(scene.face_smooth, (std::vector<uint8_t>{1, 1}));
  ASSERT_EQ(scene.vertex_normals.size(), scene.vertices.size());
  const glm::vec3 edge_normal = glm::normalize(glm::vec3(0, 1, 1));
  for (uint32_t face = 0; face < 2; ++face) {
    for (int c = 0; c < 3; ++c) {
      const uint32_t v = scene.faces[face][c];
      const glm::vec3 p = scene.vertices[v];
      const bool on_edge = p.y == 0 && p.z == 0;
      expect_near(scene.vertex_normals[v], on_edge ? edge_normal : scene.face_normals[face], 1e-6f);
    }
  }
  // The two edge corners are shared by both faces.
  EXPECT_EQ(scene.vertices.size(), 4u);
}

TEST(Load3ds, DifferentGroupsDoNotShareNormals) {
  const Scene scene = load("groups12.3ds", file_3ds({}, {folded_pair("fold", 1, 2)}));
  ASSERT_EQ(scene.face_smooth, (std::vector<uint8_t>{1, 1}));
  for (uint32_t face = 0; face < 2; ++face) {
    for (int c = 0; c < 3; ++c) {
      expect_near(scene.vertex_normals[scene.faces[face][c]], scene.face_normals[face], 1e-6f);
    }
  }
  EXPECT_EQ(scene.vertices.size(), 6u);
}

TEST(Load3ds, SmoothingListBesideTheFaceListIsRead) {
  TestMesh mesh = folded_pair("fold", 1, 1);
  mesh.smoothing_beside_face_list = true;
  const Scene scene = load("v2.3ds", file_3ds({}, {mesh}));
  EXPECT_EQ(scene.face_smooth, (std::vector<uint8_t>{1, 1}));
}

// Faces of several materials: assimp splits the mesh by material, so smoothing
// groups only land on the right faces if the loader matches them up.
TEST(Load3ds, SmoothingGroupsFollowTheirFacesThroughTheMaterialSplit) {
  TestMesh mesh;
  mesh.name = "mixed";
  for (int i = 0; i < 5; ++i) {
    const float x = 2.0f * i;
    mesh.vertices.insert(mesh.vertices.end(), {{x, 0, 0}, {x + 1, 0, 0}, {x, 1, 0}});
    mesh.faces.push_back(glm::uvec3(3 * i, 3 * i + 1, 3 * i + 2));
  }
  mesh.face_materials = {{"B", {1, 3}}, {"a", {0, 2}}};  // names match case-insensitively
  mesh.smoothing = {0, 4, 0, 8, 16};                     // face 4 has no material
  const Scene scene =
      load("split.3ds", file_3ds({plain_material("A"), plain_material("B")}, {mesh}));
  ASSERT_EQ(scene.faces.size(), 5u);
  ASSERT_EQ(scene.materials.size(), 3u);
  EXPECT_EQ(scene.materials[2].name, "%%%DEFAULT");
  ASSERT_EQ(scene.face_smooth.size(), 5u);
  for (uint32_t face = 0; face < 5; ++face) {
    const int original = static_cast<int>(std::lround((centroid(scene, face).x - 1.0f / 3) / 2));
    const char* expected_material[] = {"A", "B", "A", "B", "%%%DEFAULT"};
    EXPECT_EQ(scene.materials[scene.face_materials[face]].name, expected_material[original]);
    EXPECT_EQ(scene.face_smooth[face], mesh.smoothing[original] != 0) << "file face " << original;
  }
}

// assimp gives faces without a material to a grey material named "default"
// if the file has one, instead of adding its own.
TEST(Load3ds, FacesWithoutMaterialMayGoToTheFilesDefaultMaterial) {
  TestMesh mesh = folded_pair("fold", 0, 1);
  mesh.face_materials = {{"red", {0}}};
  const Scene scene = load("default.3ds", file_3ds({plain_material("01 - Default", glm::vec3(0.6f)),
                                                    plain_material("red", glm::vec3(1, 0, 0))},
                                                   {mesh}));
  ASSERT_EQ(scene.materials.size(), 2u);
  ASSERT_EQ(scene.faces.size(), 2u);
  for (uint32_t face = 0; face < 2; ++face) {
    const bool is_red = scene.face_normals[face].z > 0.5f;  // file face 0
    EXPECT_EQ(scene.materials[scene.face_materials[face]].name, is_red ? "red" : "01 - Default");
    EXPECT_EQ(scene.face_smooth[face], is_red ? 0 : 1);
  }
}

TEST(Load3ds, MaterialsMapTheStandardFields) {
  TestMesh mesh = flat_pair("a", 0);
  mesh.face_materials = {{"shiny", {0}}, {"dull", {1}}};
  mesh.uvs = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  const Scene scene =
      load("materials.3ds",
           file_3ds({{"shiny", {0.2f, 0.3f, 0.4f}, {0.8f, 0.6f, 0.4f}, 50, 50, "Wood.JPG"},
                     {"dull", glm::vec3(0.5f), glm::vec3(1.0f), std::nullopt, std::nullopt, ""}},
                    {mesh}));
  ASSERT_EQ(scene.materials.size(), 2u);
  const Material& shiny = scene.materials[0];
  EXPECT_EQ(shiny.name, "shiny");
  expect_near(shiny.diffuse, {0.2f, 0.3f, 0.4f}, 1e-6f);
  expect_near(shiny.specular, {0.4f, 0.3f, 0.2f}, 1e-6f);  // x strength 50%
  EXPECT_FLOAT_EQ(shiny.exponent, 64.0f);                  // 1.28 x glossiness 50
  EXPECT_EQ(shiny.texture_file, "Wood.JPG");
  const Material& dull = scene.materials[1];
  expect_near(dull.specular, glm::vec3(0.0f), 0.0f);  // no strength chunk: 0
  EXPECT_FLOAT_EQ(dull.exponent, 1.0f);               // no glossiness chunk
  EXPECT_TRUE(dull.texture_file.empty());
  // Some material has a texture, so every vertex has texture coordinates.
  ASSERT_EQ(scene.texcoords.size(), scene.vertices.size());
  for (size_t v = 0; v < scene.vertices.size(); ++v) {
    EXPECT_FLOAT_EQ(scene.texcoords[v].x, scene.vertices[v].x);
    EXPECT_FLOAT_EQ(scene.texcoords[v].y, scene.vertices[v].y);
  }
}

TEST(Load3ds, FileWithoutMaterialsGetsOneDefaultMaterial) {
  const Scene scene = load("nomaterial.3ds", file_3ds({}, {flat_pair("a", 0)}));
  ASSERT_EQ(scene.materials.size(), 1u);
  expect_near(scene.materials[0].diffuse, glm::vec3(0.3f), 1e-6f);
  EXPECT_EQ(scene.face_materials, (std::vector<uint32_t>{0, 0}));
}

TEST(Load3ds, ObjectsAreNamedRunsWithPaddingTrimmedAndDuplicatesKept) {
  const Scene scene =
      load("names.3ds",
           file_3ds({}, {flat_pair("dup", 0), flat_pair("LEMGREY   ", 5), flat_pair("dup", 10)}));
  ASSERT_EQ(scene.objects.size(), 3u);
  const char* names[] = {"dup", "LEMGREY", "dup"};
  uint32_t next_face = 0;
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(scene.objects[i].name, names[i]);
    EXPECT_EQ(scene.objects[i].first_face, next_face);
    EXPECT_EQ(scene.objects[i].face_count, 2u);
    next_face += 2;
  }
  EXPECT_NEAR(centroid(scene, 2).x, 5.5f, 0.2f);  // the second object's faces
}

TEST(Load3ds, DegenerateFacesAreDroppedWithOneWarning) {
  TestMesh mesh = flat_pair("a", 0);
  mesh.vertices.push_back({2, 0, 0});
  mesh.faces.push_back({0, 1, 4});  // collinear
  mesh.faces.push_back({2, 2, 3});  // repeated corner
  LoadReport report;
  const Scene scene = load("zero_area.3ds", file_3ds({}, {mesh}), report);
  EXPECT_EQ(scene.faces.size(), 2u);
  EXPECT_EQ(scene.objects[0].face_count, 2u);
  const auto count = std::count_if(report.warnings.begin(), report.warnings.end(),
                                   [](const std::string& w) { return contains(w, "degenerate"); });
  EXPECT_EQ(count, 1) << ::testing::PrintToString(report.warnings);
  EXPECT_TRUE(any_warning_contains(report, "2 degenerate faces (zero area) dropped"));
}

TEST(Load3ds, NonFiniteCoordinatesNameTheObject) {
  TestMesh mesh = flat_pair("broken", 0);
  mesh.vertices[1].y = std::numeric_limits<float>::infinity();
  const std::string message = load_error("inf.3ds", file_3ds({}, {mesh}), nullptr);
  EXPECT_TRUE(contains(message, "object 'broken': non-finite vertex coordinates")) << message;
}

TEST(Load3ds, AllFacesDegenerateIsAnError) {
  TestMesh mesh = flat_pair("a", 0);
  mesh.faces = {{0, 0, 1}};
  const std::string message = load_error("alldegenerate.3ds", file_3ds({}, {mesh}), nullptr);
  EXPECT_TRUE(contains(message, "no usable triangles")) << message;
}

TEST(Load3ds, CamerasAreTakenAsStoredWithHorizontalFovFromTheLens) {
  LoadReport report;
  const Scene scene = load("camera.3ds",
                           file_3ds({}, {flat_pair("a", 0)},
                                    {camera_chunk("cam1  ", {1, -10, 2}, {1, 0, 2}, 0, 50),
                                     camera_chunk("cam2", {0, 0, 5}, {3, 4, 5}, 15, 35)}),
                           report);
  ASSERT_EQ(scene.cameras.size(), 2u);
  const Camera& cam1 = scene.cameras[0];
  EXPECT_EQ(cam1.name, "cam1");
  expect_near(cam1.position, {1, -10, 2}, 0);
  expect_near(cam1.target, {1, 0, 2}, 0);
  expect_near(cam1.up, {0, 0, 1}, 0);
  EXPECT_EQ(cam1.fov_axis, FovAxis::kHorizontal);
  EXPECT_NEAR(cam1.fov_degrees, 2 * std::atan(18.0 / 50) * 180 / M_PI, 1e-4);
  EXPECT_EQ(scene.active_camera, 0);
  EXPECT_TRUE(any_warning_contains(report, "camera 'cam2': roll 15"));
}

TEST(Load3ds, CameraLookingStraightDownGetsUpY) {
  LoadReport report;
  const Scene scene =
      load("down.3ds",
           file_3ds({}, {flat_pair("a", 0)}, {camera_chunk("top", {0, 0, 10}, {0, 0, 0}, 0, 50)}),
           report);
  expect_near(scene.cameras[0].up, {0, 1, 0}, 0);
  EXPECT_TRUE(any_warning_contains(report, "camera 'top': looks along Z"));
}

TEST(Load3ds, OmniLightsBecomePointLightsOfColourTimesMultiplier) {
  LoadReport report;
  const Scene scene = load("lights.3ds",
                           file_3ds({}, {flat_pair("a", 0)},
                                    {light_chunk("lamp ", {1, 2, 3}, {0.5f, 1, 2}, 4),
                                     light_chunk("spot", {0, 0, 9}, {1, 1, 1}, 1, true)}),
                           report);
  ASSERT_EQ(scene.lights.size(), 1u);
  EXPECT_EQ(scene.lights[0].name, "lamp");
  expect_near(scene.lights[0].position, {1, 2, 3}, 0);
  expect_near(scene.lights[0].intensity, {2, 4, 8}, 1e-6f);
  EXPECT_TRUE(any_warning_contains(report, "light 'spot' left out"));
}

TEST(Load3ds, AssimpWarningsAreReportedWithTheFileNameAndTheLoggerIsRemoved) {
  ASSERT_TRUE(Assimp::DefaultLogger::isNullLogger());
  const fs::path path = write_temp("nohierarchy.3ds", file_3ds({}, {flat_pair("a", 0)}));
  LoadReport report;
  load_3ds(path, report);
  fs::remove(path);
  EXPECT_TRUE(
      any_warning_contains(report, path.string() + ": assimp warning: No hierarchy information"));
  EXPECT_TRUE(Assimp::DefaultLogger::isNullLogger());
}

TEST(Load3ds, ExistingAssimpLoggerIsKept) {
  Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);
  LoadReport report;
  load("keeplogger.3ds", file_3ds({}, {flat_pair("a", 0)}), report);
  EXPECT_FALSE(Assimp::DefaultLogger::isNullLogger());
  EXPECT_TRUE(any_warning_contains(report, "No hierarchy information"));
  Assimp::DefaultLogger::kill();
}

TEST(Load3dsErrors, EmptyTextTruncatedAndMissingFilesNameTheFile) {
  fs::path path;
  std::string message = load_error("empty.3ds", "", &path);
  EXPECT_EQ(message.rfind(path.string() + ": empty file", 0), 0u) << message;

  message = load_error("text.3ds", "this is not a 3ds file\n", &path);
  EXPECT_EQ(message.rfind(path.string() + ": cannot load 3DS: ", 0), 0u) << message;
  EXPECT_TRUE(contains(message, "it looks like a text file")) << message;

  const std::string good = file_3ds({}, {flat_pair("a", 0)});
  message = load_error("truncated.3ds", good.substr(0, good.size() - 10), &path);
  EXPECT_EQ(message.rfind(path.string() + ": cannot load 3DS: ", 0), 0u) << message;
  EXPECT_TRUE(contains(message, "truncated")) << message;

  message = load_error("tiny.3ds", good.substr(0, 5), &path);
  EXPECT_EQ(message.rfind(path.string() + ": cannot load 3DS: ", 0), 0u) << message;

  LoadReport report;
  try {
    load_3ds("/nonexistent/model.3ds", report);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()).rfind("/nonexistent/model.3ds: cannot open", 0), 0u)
        << error.what();
  }
}

TEST(Load3dsErrors, FileWithoutTrianglesIsAnError) {
  const std::string message =
      load_error("nofaces.3ds", file_3ds({plain_material("m")}, {}), nullptr);
  EXPECT_TRUE(contains(message, "cannot load 3DS")) << message;
}

// ---------------------------------------------------------------------------
// finalize_scene and initial_camera on hand-made scenes.

Scene triangle_scene() {
  Scene scene;
  scene.vertices = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 3}};
  scene.faces = {{0, 1, 2}, {0, 1, 3}};
  scene.face_normals = {{0, 0, 1}, {0, -1, 0}};
  scene.face_materials = {0, 0};
  Material material;
  material.name = "m";
  scene.materials = {material};
  scene.objects = {{"emitter", 0, 1}, {"other", 1, 1}};
  return scene;
}

std::string finalize_error(Scene scene) {
  LoadReport report;
  try {
    finalize_scene(scene, report);
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

TEST(FinalizeScene, ScalesKdAndKsWhenTheirSumExceedsOne) {
  Scene scene = triangle_scene();
  scene.materials[0].diffuse = {0.8f, 0.1f, 0.1f};
  scene.materials[0].specular = {0.5f, 0.5f, 0.5f};
  Material fine;
  fine.name = "fine";
  fine.diffuse = glm::vec3(0.5f);
  fine.specular = glm::vec3(0.5f);
  scene.materials.push_back(fine);
  LoadReport report;
  finalize_scene(scene, report);
  expect_near(scene.materials[0].diffuse, glm::vec3(0.8f, 0.1f, 0.1f) / 1.3f, 1e-6f);
  expect_near(scene.materials[0].specular, glm::vec3(0.5f) / 1.3f, 1e-6f);
  expect_near(scene.materials[1].diffuse, glm::vec3(0.5f), 0);
  EXPECT_TRUE(any_warning_contains(report, "max(kd + ks) > 1 in 1 materials"));
  EXPECT_TRUE(any_warning_contains(report, "'m' (1.3)"));
  EXPECT_EQ(report.warnings.size(), 1u);
}

TEST(FinalizeScene, AreaLightGetsTheFacesOfEveryObjectOfItsName) {
  Scene scene = triangle_scene();
  scene.objects.push_back({"emitter", 1, 1});
  scene.area_lights = {{"emitter", 5.0f, {}}};
  LoadReport report;
  finalize_scene(scene, report);
  EXPECT_EQ(scene.area_lights[0].faces, (std::vector<uint32_t>{0, 1}));
  finalize_scene(scene, report);  // idempotent
  EXPECT_EQ(scene.area_lights[0].faces, (std::vector<uint32_t>{0, 1}));
}

TEST(FinalizeScene, RejectsBrokenScenes) {
  Scene scene = triangle_scene();
  scene.area_lights = {{"nothing", 1.0f, {}}};
  EXPECT_TRUE(contains(finalize_error(scene), "area light 'nothing': no object of that name"));

  scene = triangle_scene();
  scene.faces[1].z = 4;
  EXPECT_TRUE(contains(finalize_error(scene), "face 1: vertex index 4 out of range (4 vertices)"));

  scene = triangle_scene();
  scene.face_materials[0] = 1;
  EXPECT_TRUE(contains(finalize_error(scene), "face 0: material index 1 out of range"));

  scene = triangle_scene();
  scene.face_normals[0] = {0, 0, 2};
  EXPECT_TRUE(contains(finalize_error(scene), "face 0: normal 0 0 2 is not a unit vector"));

  scene = triangle_scene();
  scene.vertices[2].x = NAN;
  EXPECT_TRUE(contains(finalize_error(scene), "vertex 2: non-finite position"));

  // Embree aborts on rays from beyond its range: such a scene is refused whole.
  scene = triangle_scene();
  scene.vertices[1].y = -2e18f;
  EXPECT_TRUE(contains(finalize_error(scene), "vertex 1: position 2 -2e+18 0 beyond +-1e18"));
  scene = triangle_scene();
  scene.lights = {PointLight{"far", {0, 0, 3e18f}, {1, 1, 1}}};
  EXPECT_TRUE(contains(finalize_error(scene), "light 'far': position 0 0 3e+18 beyond +-1e18"));

  scene = triangle_scene();
  scene.face_materials.pop_back();
  EXPECT_TRUE(contains(finalize_error(scene), "face_materials: length differs from faces"));

  scene = triangle_scene();
  scene.face_smooth = {1, 0};
  EXPECT_TRUE(contains(finalize_error(scene), "smooth faces but no vertex normals"));

  scene = triangle_scene();
  scene.objects[1].face_count = 2;
  EXPECT_TRUE(contains(finalize_error(scene), "object 'other': face range out of bounds"));

  scene = triangle_scene();
  scene.materials[0].reflection = 0.7f;
  scene.materials[0].refraction = 0.7f;
  EXPECT_TRUE(contains(finalize_error(scene), "material 'm': reflection + refraction = 1.4 > 1"));

  scene = triangle_scene();
  scene.lights = {{"l", {0, 0, 0}, {-1, 0, 0}}};
  EXPECT_TRUE(contains(finalize_error(scene), "light 'l': color -1 0 0 not >= 0"));

  scene = triangle_scene();
  scene.cameras = {Camera{}};
  scene.cameras[0].name = "c";
  scene.cameras[0].target = scene.cameras[0].position;
  EXPECT_TRUE(contains(finalize_error(scene), "camera 'c': target equals position"));

  scene = triangle_scene();
  scene.active_camera = 0;
  EXPECT_TRUE(contains(finalize_error(scene), "active_camera: index out of range"));
}

TEST(InitialCamera, HorizontalFovBecomesVerticalWithTheAspect) {
  Scene scene = triangle_scene();
  Camera camera;
  camera.position = {1, 2, 3};
  camera.target = {1, 5, 3};
  camera.fov_degrees = 90;
  camera.fov_axis = FovAxis::kHorizontal;
  scene.cameras = {camera};
  scene.active_camera = 0;
  const CameraView frame = initial_camera(scene, 200, 100);
  EXPECT_NEAR(frame.vertical_fov_degrees, 2 * std::atan(0.5) * 180 / M_PI, 1e-4);
  expect_near(frame.position, {1, 2, 3}, 0);
  expect_near(frame.target, {1, 5, 3}, 0);
  expect_near(frame.up, {0, 0, 1}, 0);

  scene.cameras[0].fov_axis = FovAxis::kVertical;
  EXPECT_FLOAT_EQ(initial_camera(scene, 200, 100).vertical_fov_degrees, 90);
}

// Every vertex is in front of the camera and inside both FOVs.
void expect_frames_all_vertices(const Scene& scene, uint32_t width, uint32_t height) {
  const CameraView frame = initial_camera(scene, width, height);
  expect_near(frame.up, {0, 0, 1}, 0);
  EXPECT_LT(frame.position.y, frame.target.y);  // from the -Y side
  EXPECT_GT(frame.position.z, frame.target.z);  // and from above
  const glm::vec3 forward = glm::normalize(frame.target - frame.position);
  const glm::vec3 right = glm::normalize(glm::cross(forward, frame.up));
  const glm::vec3 up = glm::cross(right, forward);
  const float tan_v = std::tan(glm::radians(frame.vertical_fov_degrees) / 2);
  const float tan_h = tan_v * width / height;
  for (const glm::vec3& v : scene.vertices) {
    const glm::vec3 d = v - frame.position;
    const float depth = glm::dot(d, forward);
    ASSERT_GT(depth, 0);
    EXPECT_LE(std::abs(glm::dot(d, right)) / depth, tan_h);
    EXPECT_LE(std::abs(glm::dot(d, up)) / depth, tan_v);
  }
}

TEST(InitialCamera, WithoutACameraFramesTheBoundingBox) {
  Scene scene = triangle_scene();
  expect_frames_all_vertices(scene, 320, 240);
  expect_frames_all_vertices(scene, 100, 400);  // portrait: the horizontal FOV limits
  const CameraView frame = initial_camera(scene, 320, 240);
  expect_near(frame.target, {1, 1, 1.5f}, 1e-6f);
  EXPECT_FLOAT_EQ(frame.vertical_fov_degrees, 45);
}

TEST(InitialCamera, ZeroImageSizeIsAnError) {
  EXPECT_THROW(initial_camera(triangle_scene(), 0, 10), InputError);
}

// ---------------------------------------------------------------------------
// The shared scenes (SCENE-CONVENTIONS.md), checked against their README.txt.

// The repository's copy if there is one, else the shared one.
std::optional<fs::path> scene_dir(const std::string& name) {
  const fs::path in_repo = fs::path(DTRACER_SOURCE_DIR) / "scenes" / name;
  if (fs::exists(in_repo / (name + ".3ds"))) return in_repo;
  const std::optional<fs::path> shared = shared_data(fs::path("scenes") / name);
  if (shared && fs::exists(*shared / (name + ".3ds"))) return *shared;
  return std::nullopt;
}

#define LOAD_SHARED_SCENE(name, with_config)                   \
  const std::optional<fs::path> dir = scene_dir(name);         \
  if (!dir) GTEST_SKIP() << "scene " << name << " not found";  \
  LoadReport report;                                           \
  const fs::path config = *dir / (std::string(name) + ".cfg"); \
  const Scene scene =                                          \
      load_scene(*dir / (std::string(name) + ".3ds"), (with_config) ? &config : nullptr, report)

const Object& object_named(const Scene& scene, const std::string& name) {
  for (const Object& object : scene.objects) {
    if (object.name == name) return object;
  }
  ADD_FAILURE() << "no object " << name;
  static const Object none;
  return none;
}

const Material& material_named(const Scene& scene, const std::string& name) {
  for (const Material& material : scene.materials) {
    if (material.name == name) return material;
  }
  ADD_FAILURE() << "no material " << name;
  static const Material none;
  return none;
}

void expect_objects(const Scene& scene,
                    const std::vector<std::pair<std::string, uint32_t>>& name_and_faces) {
  ASSERT_EQ(scene.objects.size(), name_and_faces.size());
  uint32_t next_face = 0;
  for (size_t i = 0; i < name_and_faces.size(); ++i) {
    EXPECT_EQ(scene.objects[i].name, name_and_faces[i].first);
    EXPECT_EQ(scene.objects[i].face_count, name_and_faces[i].second) << name_and_faces[i].first;
    EXPECT_EQ(scene.objects[i].first_face, next_face);
    next_face += scene.objects[i].face_count;
  }
  EXPECT_EQ(next_face, scene.faces.size());
}

template <class F>
void for_each_vertex(const Scene& scene, const Object& object, F&& f) {
  for (uint32_t face = object.first_face; face < object.first_face + object.face_count; ++face) {
    for (int c = 0; c < 3; ++c) f(scene.vertices[scene.faces[face][c]]);
  }
}

float object_area(const Scene& scene, const Object& object) {
  double area = 0;
  for (uint32_t f = object.first_face; f < object.first_face + object.face_count; ++f) {
    area += face_area(scene, f);
  }
  return static_cast<float>(area);
}

size_t distinct_vertices(const Scene& scene, const Object& object) {
  std::vector<uint32_t> used;
  for (uint32_t f = object.first_face; f < object.first_face + object.face_count; ++f) {
    for (int c = 0; c < 3; ++c) used.push_back(scene.faces[f][c]);
  }
  std::sort(used.begin(), used.end());
  return std::unique(used.begin(), used.end()) - used.begin();
}

// An icosphere: every vertex at the radius, every normal pointing out (or in).
void expect_sphere(const Scene& scene, const Object& object, const glm::vec3& centre, float radius,
                   bool outward) {
  for_each_vertex(scene, object, [&](const glm::vec3& v) {
    EXPECT_NEAR(glm::length(v - centre), radius, 1e-4f * radius);
  });
  for (uint32_t f = object.first_face; f < object.first_face + object.face_count; ++f) {
    const float facing =
        glm::dot(scene.face_normals[f], glm::normalize(centroid(scene, f) - centre));
    EXPECT_GT(outward ? facing : -facing, 0.9f) << "face " << f;
  }
}

void expect_flat_scene(const Scene& scene) {
  EXPECT_TRUE(scene.vertex_normals.empty());
  EXPECT_TRUE(scene.face_smooth.empty());
  EXPECT_TRUE(scene.texcoords.empty());
}

void expect_view_camera(const Scene& scene, const glm::vec3& position, const glm::vec3& target,
                        float vertical_fov) {
  ASSERT_GE(scene.active_camera, 0);
  EXPECT_EQ(scene.cameras[scene.active_camera].name, "view");
  const CameraView frame = initial_camera(scene, 320, 240);
  expect_near(frame.position, position, 1e-4f);
  expect_near(frame.target, target, 1e-4f);
  expect_near(frame.up, {0, 0, 1}, 0);
  EXPECT_FLOAT_EQ(frame.vertical_fov_degrees, vertical_fov);
}

float area_light_area(const Scene& scene, const AreaLight& light) {
  double area = 0;
  for (uint32_t f : light.faces) area += face_area(scene, f);
  return static_cast<float>(area);
}

TEST(SharedScenes, Cornell) {
  LOAD_SHARED_SCENE("cornell", true);
  expect_objects(scene, {{"walls", 6},
                         {"redwall", 2},
                         {"greenwall", 2},
                         {"shortblock", 10},
                         {"tallblock", 10},
                         {"light", 2}});
  ASSERT_EQ(scene.materials.size(), 4u);
  expect_near(material_named(scene, "red").diffuse, {0.63f, 0.065f, 0.05f}, 1e-6f);
  expect_near(material_named(scene, "white").specular, glm::vec3(0), 0);
  expect_flat_scene(scene);
  // The light quad: Cornell y = 548.7 is z here, x 213..343, Cornell z 227..332 is -y here.
  const Object& light = object_named(scene, "light");
  for_each_vertex(scene, light, [](const glm::vec3& v) {
    EXPECT_NEAR(v.z, 548.7f, 1e-3f);
    EXPECT_TRUE(v.x == 213 || v.x == 343) << v.x;
    EXPECT_TRUE(v.y == -227 || v.y == -332) << v.y;
  });
  for (uint32_t f = light.first_face; f < light.first_face + 2; ++f) {
    expect_near(scene.face_normals[f], {0, 0, -1}, 1e-6f);  // facing down
  }
  // The floor (in 'walls') is z = 0 facing up.
  bool floor_found = false;
  const Object& walls = object_named(scene, "walls");
  for (uint32_t f = walls.first_face; f < walls.first_face + walls.face_count; ++f) {
    if (std::abs(centroid(scene, f).z) < 1e-3f) {
      floor_found = true;
      expect_near(scene.face_normals[f], {0, 0, 1}, 1e-6f);
    }
  }
  EXPECT_TRUE(floor_found);
  // Area light: L_e = P c / (pi A) = (17, 12, 4).
  ASSERT_EQ(scene.area_lights.size(), 1u);
  const AreaLight& emitter = scene.area_lights[0];
  EXPECT_EQ(emitter.faces.size(), 2u);
  const float area = area_light_area(scene, emitter);
  EXPECT_NEAR(area, 13650.0f, 0.1f);
  const glm::vec3 radiance =
      emitter.power * material_named(scene, "light").diffuse / (float(M_PI) * area);
  expect_near(radiance, {17, 12, 4}, 1e-3f);
  EXPECT_TRUE(scene.lights.empty());
  // The config's camera is active; the 3DS camera is still there.
  expect_view_camera(scene, {278, 800, 273}, {278, 0, 273}, 30);
  ASSERT_EQ(scene.cameras.size(), 2u);
}

TEST(SharedScenes, CornellWithoutConfigUsesThe3dsCamera) {
  LOAD_SHARED_SCENE("cornell", false);
  ASSERT_EQ(scene.cameras.size(), 1u);
  EXPECT_EQ(scene.active_camera, 0);
  EXPECT_EQ(scene.cameras[0].fov_axis, FovAxis::kHorizontal);
  EXPECT_NEAR(scene.cameras[0].fov_degrees, 39.3f, 0.05f);  // README: horizontal ~39.3
  const CameraView frame = initial_camera(scene, 320, 240);
  EXPECT_NEAR(frame.vertical_fov_degrees, 30.0f, 0.01f);
  expect_near(frame.position, {278, 800, 273}, 1e-3f);
  expect_near(frame.target, {278, 0, 273}, 1e-3f);
  EXPECT_TRUE(scene.area_lights.empty());
}

TEST(SharedScenes, CornellMirror) {
  LOAD_SHARED_SCENE("cornell-mirror", true);
  expect_objects(scene, {{"walls", 6},
                         {"redwall", 2},
                         {"greenwall", 2},
                         {"shortblock", 10},
                         {"light", 2},
                         {"sphere", 5120}});
  ASSERT_EQ(scene.materials.size(), 5u);
  const Object& sphere = object_named(scene, "sphere");
  EXPECT_EQ(distinct_vertices(scene, sphere), 2562u);
  expect_sphere(scene, sphere, {368.5f, -351.25f, 100}, 100, true);
  const Material& mirror = material_named(scene, "mirror");
  EXPECT_FLOAT_EQ(mirror.reflection, 1);
  expect_near(mirror.diffuse, glm::vec3(0), 0);
  for (uint32_t f = sphere.first_face; f < sphere.first_face + sphere.face_count; ++f) {
    EXPECT_EQ(scene.materials[scene.face_materials[f]].name, "mirror");
  }
  ASSERT_EQ(scene.area_lights.size(), 1u);
  EXPECT_NEAR(area_light_area(scene, scene.area_lights[0]), 13650.0f, 0.1f);
  expect_view_camera(scene, {278, 800, 273}, {278, 0, 273}, 30);
  expect_flat_scene(scene);
}

TEST(SharedScenes, Furnace) {
  LOAD_SHARED_SCENE("furnace", true);
  expect_objects(scene, {{"sphere", 1152}, {"lightcap", 128}});
  ASSERT_EQ(scene.materials.size(), 2u);
  expect_sphere(scene, object_named(scene, "sphere"), {0, 0, 0}, 1, false);
  expect_sphere(scene, object_named(scene, "lightcap"), {0, 0, 0}, 1, false);
  EXPECT_NEAR(object_area(scene, object_named(scene, "sphere")), 11.257719f, 1e-4f);
  EXPECT_NEAR(object_area(scene, object_named(scene, "lightcap")), 1.248773f, 1e-5f);
  // The cap is the top of the sphere.
  const Object& cap = object_named(scene, "lightcap");
  for (uint32_t f = cap.first_face; f < cap.first_face + cap.face_count; ++f) {
    EXPECT_GT(centroid(scene, f).z, 0.7f);
  }
  ASSERT_EQ(scene.area_lights.size(), 1u);
  EXPECT_EQ(scene.area_lights[0].faces.size(), 128u);
  EXPECT_FLOAT_EQ(scene.area_lights[0].power, 10);
  expect_near(material_named(scene, "grey").diffuse, glm::vec3(0.8f), 1e-6f);
  expect_view_camera(scene, {0, 0, 0}, {1, 0, 0.7f}, 60);
  expect_flat_scene(scene);
}

TEST(SharedScenes, Glossy) {
  LOAD_SHARED_SCENE("glossy", true);
  expect_objects(
      scene, {{"floor", 2}, {"ball10", 5120}, {"ball100", 5120}, {"ball1000", 5120}, {"light", 2}});
  ASSERT_EQ(scene.materials.size(), 5u);
  expect_sphere(scene, object_named(scene, "ball10"), {-1.3f, 0, 0.5f}, 0.5f, true);
  expect_sphere(scene, object_named(scene, "ball100"), {0, 0, 0.5f}, 0.5f, true);
  expect_sphere(scene, object_named(scene, "ball1000"), {1.3f, 0, 0.5f}, 0.5f, true);
  const float exponents[] = {10, 100, 1000};
  const char* names[] = {"phong10", "phong100", "phong1000"};
  for (int i = 0; i < 3; ++i) {
    const Material& m = material_named(scene, names[i]);
    EXPECT_FLOAT_EQ(m.exponent, exponents[i]);
    expect_near(m.diffuse, glm::vec3(0.2f), 1e-6f);
    expect_near(m.specular, glm::vec3(0.7f), 1e-6f);
  }
  const Object& floor = object_named(scene, "floor");
  for_each_vertex(scene, floor, [](const glm::vec3& v) {
    EXPECT_EQ(v.z, 0);
    EXPECT_EQ(std::abs(v.x), 5);
    EXPECT_EQ(std::abs(v.y), 5);
  });
  expect_near(scene.face_normals[floor.first_face], {0, 0, 1}, 1e-6f);
  const Object& light = object_named(scene, "light");
  for_each_vertex(scene, light, [](const glm::vec3& v) { EXPECT_FLOAT_EQ(v.z, 3); });
  expect_near(scene.face_normals[light.first_face], {0, 0, -1}, 1e-6f);
  ASSERT_EQ(scene.area_lights.size(), 1u);
  EXPECT_NEAR(area_light_area(scene, scene.area_lights[0]), 1.0f, 1e-5f);
  EXPECT_FLOAT_EQ(scene.area_lights[0].power, 30);
  expect_view_camera(scene, {0, -6, 2}, {0, 0, 0.5f}, 30);
  expect_flat_scene(scene);
}

// Without the config, n comes from the stored glossiness by n = 1.28 g.
TEST(SharedScenes, GlossyExponentsFromThe3dsFile) {
  LOAD_SHARED_SCENE("glossy", false);
  EXPECT_NEAR(material_named(scene, "phong10").exponent, 10.24f, 1e-4f);    // g = 8
  EXPECT_NEAR(material_named(scene, "phong100").exponent, 99.84f, 1e-4f);   // g = 78
  EXPECT_NEAR(material_named(scene, "phong1000").exponent, 128.0f, 1e-4f);  // g = 100
  expect_near(material_named(scene, "phong100").specular, glm::vec3(0.7f), 1e-6f);
}

TEST(SharedScenes, Whitted) {
  LOAD_SHARED_SCENE("whitted", true);
  expect_objects(scene,
                 {{"floorred", 64}, {"flooryel", 64}, {"mirrorball", 5120}, {"glassball", 5120}});
  ASSERT_EQ(scene.materials.size(), 4u);
  for (const char* name : {"floorred", "flooryel"}) {
    const Object& floor = object_named(scene, name);
    for_each_vertex(scene, floor, [](const glm::vec3& v) {
      EXPECT_EQ(v.z, 0);
      EXPECT_LE(std::abs(v.x), 4);
      EXPECT_LE(std::abs(v.y), 4);
    });
    for (uint32_t f = floor.first_face; f < floor.first_face + floor.face_count; ++f) {
      expect_near(scene.face_normals[f], {0, 0, 1}, 1e-6f);
    }
    EXPECT_NEAR(object_area(scene, floor), 32.0f, 1e-4f);  // half of the 8 x 8 board
  }
  expect_sphere(scene, object_named(scene, "mirrorball"), {-0.9f, 0.8f, 0.9f}, 0.9f, true);
  expect_sphere(scene, object_named(scene, "glassball"), {0.9f, -0.7f, 0.7f}, 0.7f, true);
  const Material& mirror = material_named(scene, "mirror");
  EXPECT_FLOAT_EQ(mirror.reflection, 0.9f);
  EXPECT_FLOAT_EQ(mirror.exponent, 60);
  expect_near(mirror.specular, glm::vec3(0.5f), 1e-6f);
  const Material& glass = material_named(scene, "glass");
  EXPECT_FLOAT_EQ(glass.refraction, 0.9f);
  EXPECT_FLOAT_EQ(glass.ior, 1.5f);
  ASSERT_EQ(scene.lights.size(), 2u);
  EXPECT_EQ(scene.lights[0].name, "lamp1");
  expect_near(scene.lights[0].position, {-3, -4, 6}, 1e-6f);
  expect_near(scene.lights[0].intensity, {60, 60, 60}, 1e-4f);
  EXPECT_EQ(scene.lights[1].name, "lamp2");
  expect_near(scene.lights[1].position, {4, -2, 4}, 1e-6f);
  expect_near(scene.lights[1].intensity, {25, 25, 22}, 1e-4f);
  EXPECT_TRUE(scene.area_lights.empty());
  expect_view_camera(scene, {0, -6.5f, 2.2f}, {0, 0, 0.7f}, 40);
  expect_flat_scene(scene);
}

// The 3DS file alone already holds the lights as the config sets them: the
// colour -> intensity mapping is the identity (times the multiplier).
TEST(SharedScenes, WhittedLightsAndExponentsFromThe3dsFile) {
  LOAD_SHARED_SCENE("whitted", false);
  ASSERT_EQ(scene.lights.size(), 2u);
  expect_near(scene.lights[0].intensity, {60, 60, 60}, 1e-4f);
  expect_near(scene.lights[1].intensity, {25, 25, 22}, 1e-4f);
  EXPECT_NEAR(material_named(scene, "mirror").exponent, 60.16f, 1e-4f);  // g = 47
  const CameraView frame = initial_camera(scene, 320, 240);
  EXPECT_NEAR(frame.vertical_fov_degrees, 40.0f, 0.01f);
}

}  // namespace
}  // namespace dtracer
