#include "core/loader/scene_loader.h"

#include "core/loader/texture_loader.h"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/DefaultLogger.hpp>
#include <assimp/Importer.hpp>
#include <assimp/LogStream.hpp>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <iterator>
#include <optional>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "core/loader/scene_config.h"
#include "core/scene/scene_validate.h"
#include "core/util/error.h"

namespace dtracer {
namespace {

// ---------------------------------------------------------------------------
// Reading the 3DS chunks ourselves, for what assimp's importer does not pass
// on: smoothing groups (assimp only uses them to compute vertex normals, and
// it smooths group-0 faces with all their neighbours, so flat faces cannot be
// told from its normals), the file's glossiness and strength percentages
// (assimp drops them unless the shading mode is Phong or Metal, and scales
// them differently for integer and float chunks), the file's mesh names
// (assimp names its meshes by index and, without a keyframer, its nodes
// "3DSMesh_<i>"), and cameras (assimp keeps a normalized direction instead of
// the target and, with a keyframer, has the position both in the camera and
// in its node). The walk mirrors the parts of assimp's 3DSLoader.cpp that
// decide the order of meshes and faces, so that the two can be matched. It
// also keeps the stored vertices, to check assimp's keyframer placement.

constexpr uint16_t kChunkMain = 0x4D4D;
constexpr uint16_t kChunkEditor = 0x3D3D;
constexpr uint16_t kChunkObject = 0x4000;
constexpr uint16_t kChunkTriMesh = 0x4100;
constexpr uint16_t kChunkVertexList = 0x4110;
constexpr uint16_t kChunkFaceList = 0x4120;
constexpr uint16_t kChunkFaceMaterial = 0x4130;
constexpr uint16_t kChunkSmoothingGroups = 0x4150;
constexpr uint16_t kChunkCamera = 0x4700;
constexpr uint16_t kChunkMaterial = 0xAFFF;
constexpr uint16_t kChunkMaterialName = 0xA000;
constexpr uint16_t kChunkGlossiness = 0xA040;
constexpr uint16_t kChunkGlossStrength = 0xA041;
constexpr uint16_t kChunkIntPercent = 0x0030;
constexpr uint16_t kChunkFloatPercent = 0x0031;
constexpr size_t kChunkHeaderSize = 6;
constexpr uint32_t kNoMaterial = 0xFFFFFFFF;

// The Phong exponent of a 3DS glossiness percentage g: n = 1.28 g, the 0..128
// OpenGL GL_SHININESS scale that the shared scenes were written with.
constexpr float kExponentPerGlossPercent = 1.28f;
// The 3DS camera lens is in mm on a 36 mm wide film.
constexpr float kHalfFilmWidthMm = 18.0f;
constexpr float kFallbackHorizontalFov = 45.0f;
// A placement this far (relative to the object's size) from the stored
// vertices is reported; float rounding through assimp's matrices stays far below.
constexpr float kPlacementTolerance = 1e-4f;
constexpr size_t kMaxNamesInWarning = 5;
constexpr const char* kMemoryFileName = "$$$___magic___$$$.3ds";  // assimp's name for a buffer

struct RawMesh {
  std::string name;
  std::vector<glm::vec3> vertices;               // as stored: world space
  std::vector<std::array<uint16_t, 3>> corners;  // per face, into vertices
  std::vector<uint32_t> smoothing_groups;        // per face, 0 = flat
  std::vector<uint32_t> materials;               // per face: file material index or kNoMaterial
};

struct RawMaterial {
  std::string name;
  std::optional<float> glossiness_percent;
  std::optional<float> strength_percent;
};

struct RawCamera {
  std::string name;
  glm::vec3 position{0.0f};
  glm::vec3 target{0.0f};
  float roll_degrees = 0.0f;
  float lens_mm = 0.0f;
};

struct Raw3ds {
  std::vector<RawMesh> meshes;
  std::vector<RawMaterial> materials;
  std::vector<RawCamera> cameras;
  std::string problem;  // why the walk stopped early; empty if it read everything
};

class RawFormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Little-endian reads within [pos, end) of the file.
class ByteReader {
 public:
  ByteReader(const uint8_t* file_begin, const uint8_t* begin, const uint8_t* end)
      : file_begin_(file_begin), pos_(begin), end_(end) {}

  size_t remaining() const { return static_cast<size_t>(end_ - pos_); }
  size_t offset() const { return static_cast<size_t>(pos_ - file_begin_); }

  uint16_t u16() { return static_cast<uint16_t>(read_le(2)); }
  uint32_t u32() { return static_cast<uint32_t>(read_le(4)); }
  float f32() { return std::bit_cast<float>(u32()); }
  glm::vec3 vec3() {
    const float x = f32(), y = f32();
    return {x, y, f32()};
  }

  std::string cstring() {
    const uint8_t* nul = std::find(pos_, end_, uint8_t{0});
    if (nul == end_)
      throw RawFormatError("unterminated name at offset " + std::to_string(offset()));
    std::string text(pos_, nul);
    pos_ = nul + 1;
    return text;
  }

  void skip(size_t bytes) {
    need(bytes);
    pos_ += bytes;
  }

  // A reader over the next `bytes` bytes; this one moves past them.
  ByteReader take(size_t bytes) {
    need(bytes);
    ByteReader part(file_begin_, pos_, pos_ + bytes);
    pos_ += bytes;
    return part;
  }

 private:
  void need(size_t bytes) const {
    if (bytes > remaining()) {
      throw RawFormatError("data runs past its chunk at offset " + std::to_string(offset()));
    }
  }

  uint64_t read_le(size_t bytes) {
    need(bytes);
    uint64_t value = 0;
    for (size_t i = 0; i < bytes; ++i) value |= uint64_t{pos_[i]} << (8 * i);
    pos_ += bytes;
    return value;
  }

  const uint8_t* file_begin_;
  const uint8_t* pos_;
  const uint8_t* end_;
};

struct Chunk {
  uint16_t id;
  ByteReader body;
};

// The next chunk in `parent`, or nothing once fewer bytes than a header remain
// (assimp stops there too).
std::optional<Chunk> next_chunk(ByteReader& parent) {
  if (parent.remaining() < kChunkHeaderSize) return std::nullopt;
  const size_t offset = parent.offset();
  const uint16_t id = parent.u16();
  const uint32_t size = parent.u32();
  if (size < kChunkHeaderSize || size - kChunkHeaderSize > parent.remaining()) {
    char id_text[8];
    std::snprintf(id_text, sizeof id_text, "0x%04X", id);
    throw RawFormatError("chunk " + std::string(id_text) + " at offset " + std::to_string(offset) +
                         " claims " + std::to_string(size) + " bytes, its parent has " +
                         std::to_string(parent.remaining() + kChunkHeaderSize) + " left");
  }
  return Chunk{id, parent.take(size - kChunkHeaderSize)};
}

bool equal_ignoring_case(const std::string& a, const std::string& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](char x, char y) {
    return std::tolower(static_cast<unsigned char>(x)) ==
           std::tolower(static_cast<unsigned char>(y));
  });
}

// A percentage sub-chunk as 0..100 (float percentages are stored as 0..1).
std::optional<float> read_percentage(ByteReader body) {
  const std::optional<Chunk> chunk = next_chunk(body);
  if (!chunk) return std::nullopt;
  ByteReader value = chunk->body;
  if (chunk->id == kChunkIntPercent) return static_cast<float>(value.u16());
  if (chunk->id == kChunkFloatPercent) return value.f32() * 100.0f;
  return std::nullopt;
}

class Raw3dsReader {
 public:
  explicit Raw3dsReader(Raw3ds& out) : out_(out) {}

  void read_file(ByteReader file) {
    while (std::optional<Chunk> chunk = next_chunk(file)) {
      if (chunk->id == kChunkMain) read_main(chunk->body);
    }
  }

 private:
  void read_main(ByteReader body) {
    while (std::optional<Chunk> chunk = next_chunk(body)) {
      if (chunk->id == kChunkEditor) read_editor(chunk->body);
    }
  }

  void read_editor(ByteReader body) {
    while (std::optional<Chunk> chunk = next_chunk(body)) {
      if (chunk->id == kChunkObject) {
        const std::string name = chunk->body.cstring();
        read_object(name, chunk->body);
      } else if (chunk->id == kChunkMaterial) {
        // assimp names a material without a name chunk like this.
        out_.materials.push_back({"UNNAMED_" + std::to_string(out_.materials.size()), {}, {}});
        read_material(chunk->body);
      }
    }
  }

  void read_object(const std::string& name, ByteReader body) {
    while (std::optional<Chunk> chunk = next_chunk(body)) {
      if (chunk->id == kChunkTriMesh) {
        out_.meshes.emplace_back().name = name;
        read_trimesh(chunk->body);
      } else if (chunk->id == kChunkCamera) {
        read_camera(name, chunk->body);
      }
    }
  }

  // 3DS version 2 files (celestia/apollo) put the smoothing list beside the
  // face list instead of inside it. assimp reads it only inside; both are read
  // here, the one beside once all faces are known.
  void read_trimesh(ByteReader body) {
    RawMesh& mesh = out_.meshes.back();
    std::optional<ByteReader> smoothing_beside_faces;
    while (std::optional<Chunk> chunk = next_chunk(body)) {
      if (chunk->id == kChunkVertexList) read_vertices(mesh, chunk->body);
      if (chunk->id == kChunkFaceList) read_face_list(chunk->body);
      if (chunk->id == kChunkSmoothingGroups) smoothing_beside_faces = chunk->body;
    }
    if (smoothing_beside_faces) read_smoothing_groups(mesh, *smoothing_beside_faces);
  }

  static void read_vertices(RawMesh& mesh, ByteReader body) {
    const uint16_t count = body.u16();
    for (uint16_t i = 0; i < count; ++i) mesh.vertices.push_back(body.vec3());
  }

  // Like assimp: a further face list appends faces, a smoothing list covers the
  // mesh's first faces, and face-material lists index all faces so far.
  void read_face_list(ByteReader body) {
    RawMesh& mesh = out_.meshes.back();
    const uint16_t count = body.u16();
    for (uint16_t i = 0; i < count; ++i) {
      const uint16_t a = body.u16(), b = body.u16(), c = body.u16();
      body.u16();  // edge visibility flags
      mesh.corners.push_back({a, b, c});
    }
    mesh.smoothing_groups.resize(mesh.smoothing_groups.size() + count, 0);
    mesh.materials.resize(mesh.materials.size() + count, kNoMaterial);
    while (std::optional<Chunk> chunk = next_chunk(body)) {
      if (chunk->id == kChunkSmoothingGroups) read_smoothing_groups(mesh, chunk->body);
      if (chunk->id == kChunkFaceMaterial) read_face_materials(mesh, chunk->body);
    }
  }

  static void read_smoothing_groups(RawMesh& mesh, ByteReader body) {
    const size_t count = body.remaining() / 4;
    if (count > mesh.smoothing_groups.size()) {
      throw RawFormatError("more smoothing groups than faces in mesh '" + mesh.name + "'");
    }
    for (size_t i = 0; i < count; ++i) mesh.smoothing_groups[i] = body.u32();
  }

  // assimp looks the name up case-insensitively among the materials read so far.
  void read_face_materials(RawMesh& mesh, ByteReader body) {
    const std::string name = body.cstring();
    uint32_t material = kNoMaterial;
    for (size_t i = 0; i < out_.materials.size(); ++i) {
      if (!out_.materials[i].name.empty() && equal_ignoring_case(name, out_.materials[i].name)) {
        material = static_cast<uint32_t>(i);
        break;
      }
    }
    const uint16_t count = body.u16();
    for (uint16_t i = 0; i < count; ++i) {
      const uint16_t face = body.u16();
      if (face < mesh.materials.size()) mesh.materials[face] = material;
    }
  }

  void read_material(ByteReader body) {
    RawMaterial& material = out_.materials.back();
    while (std::optional<Chunk> chunk = next_chunk(body)) {
      if (chunk->id == kChunkMaterialName) {
        const std::string name = chunk->body.cstring();
        if (!name.empty()) material.name = name;
      } else if (chunk->id == kChunkGlossiness) {
        material.glossiness_percent = read_percentage(chunk->body);
      } else if (chunk->id == kChunkGlossStrength) {
        material.strength_percent = read_percentage(chunk->body);
      }
    }
  }

  void read_camera(const std::string& name, ByteReader body) {
    RawCamera camera;
    camera.name = name;
    camera.position = body.vec3();
    camera.target = body.vec3();
    camera.roll_degrees = body.f32();
    camera.lens_mm = body.f32();
    out_.cameras.push_back(camera);
  }

  Raw3ds& out_;
};

// Never throws: a damaged file gives what could be read and a problem.
Raw3ds read_raw_3ds(const std::vector<uint8_t>& bytes) {
  Raw3ds raw;
  try {
    Raw3dsReader(raw).read_file(
        ByteReader(bytes.data(), bytes.data(), bytes.data() + bytes.size()));
  } catch (const RawFormatError& error) {
    raw.problem = error.what();
  }
  return raw;
}

// Why assimp may have failed, in words a user can act on; empty if unknown.
std::string failure_hint(const std::vector<uint8_t>& bytes, const Raw3ds& raw) {
  if (bytes.size() < kChunkHeaderSize) return "the file is too short to be a 3DS file";
  ByteReader header(bytes.data(), bytes.data(), bytes.data() + bytes.size());
  const uint16_t id = header.u16();
  const uint32_t size = header.u32();
  if (id != kChunkMain) {
    const bool text = std::all_of(bytes.begin(), bytes.begin() + kChunkHeaderSize,
                                  [](uint8_t c) { return std::isprint(c) || std::isspace(c); });
    return std::string("it does not start with the 3DS main chunk 0x4D4D") +
           (text ? "; it looks like a text file" : "") + ", so it is not a 3DS file";
  }
  if (size > bytes.size()) {
    return "its main chunk claims " + std::to_string(size) + " bytes but the file has " +
           std::to_string(bytes.size()) +
           ": the file is truncated, or a text-mode transfer changed its line endings";
  }
  if (!raw.problem.empty()) return "its chunk structure is damaged: " + raw.problem;
  return {};
}

// ---------------------------------------------------------------------------
// assimp's log, captured while it imports.

class AssimpLogCapture {
 public:
  AssimpLogCapture() {
    if (Assimp::DefaultLogger::isNullLogger()) {
      Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);  // no file, no console
      created_logger_ = true;
    }
    Assimp::DefaultLogger::get()->attachStream(&stream_, kSeverities);
  }

  ~AssimpLogCapture() {
    // Detaching all severities hands the stream back to us.
    Assimp::DefaultLogger::get()->detachStream(&stream_, kSeverities);
    if (created_logger_) Assimp::DefaultLogger::kill();
  }

  AssimpLogCapture(const AssimpLogCapture&) = delete;
  AssimpLogCapture& operator=(const AssimpLogCapture&) = delete;

  const std::vector<std::string>& messages() const { return stream_.messages; }

 private:
  static constexpr unsigned kSeverities = Assimp::Logger::Warn | Assimp::Logger::Err;

  // Messages arrive as "Warn,  T0: text\n" or "Error, T0: text\n".
  struct Stream : Assimp::LogStream {
    void write(const char* message) override {
      std::string_view text(message);
      const bool error = text.starts_with("Error");
      if (const size_t colon = text.find(": "); colon != std::string_view::npos) {
        text.remove_prefix(colon + 2);
      }
      while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) {
        text.remove_suffix(1);
      }
      // The logger's own note when it drops a repeated line, not a finding.
      if (text == "Skipping one or more lines with the same contents") return;
      std::string line =
          std::string(error ? "assimp error: " : "assimp warning: ") + std::string(text);
      if (std::find(messages.begin(), messages.end(), line) == messages.end()) {
        messages.push_back(std::move(line));
      }
    }
    std::vector<std::string> messages;
  };

  Stream stream_;
  bool created_logger_ = false;
};

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (size_t pos = text.find(from); pos != std::string::npos;
       pos = text.find(from, pos + to.size())) {
    text.replace(pos, from.size(), to);
  }
  return text;
}

// The file is imported from memory with the "3ds" hint, so that its content
// and not its name picks the importer; assimp then calls it kMemoryFileName.
const aiScene* import_with_assimp(Assimp::Importer& importer, const std::vector<uint8_t>& bytes,
                                  const Raw3ds& raw, const std::string& file, LoadReport& report) {
  const aiScene* scene = nullptr;
  {
    AssimpLogCapture capture;
    scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), aiProcess_ValidateDataStructure,
                                        "3ds");
    for (const std::string& message : capture.messages()) {
      report.warnings.push_back(file + ": " + replace_all(message, kMemoryFileName, file));
    }
  }
  if (!scene || !scene->mRootNode || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    const std::string reason = replace_all(importer.GetErrorString(), kMemoryFileName, file);
    const std::string hint = failure_hint(bytes, raw);
    throw InputError(file + ": cannot load 3DS: " + (reason.empty() ? "incomplete scene" : reason) +
                     (hint.empty() ? "" : " (" + hint + ")"));
  }
  return scene;
}

// ---------------------------------------------------------------------------
// Matching assimp's meshes to the file's.
//
// assimp names mesh k of the file "k" and splits it by material: one aiMesh per
// material index p in increasing order, holding the faces of that material in
// file order. Faces without a known material go to a default material whose
// index assimp picks by a heuristic; it is found here as the one index that
// makes every submesh's face count agree. If the counts cannot agree, the
// match is given up (all faces flat, names from the nodes).

struct SourceMap {
  bool matched = false;
  std::vector<uint32_t> file_mesh;                // per aiMesh
  std::vector<std::vector<uint32_t>> file_faces;  // per aiMesh, per face
};

std::optional<uint32_t> file_mesh_index(const aiMesh& mesh, size_t file_meshes) {
  const std::string_view name(mesh.mName.C_Str());
  uint32_t index = 0;
  const auto [end, error] = std::from_chars(name.data(), name.data() + name.size(), index);
  if (error != std::errc() || end != name.data() + name.size() || index >= file_meshes) {
    return std::nullopt;
  }
  return index;
}

uint32_t final_material(uint32_t file_material, uint32_t default_material) {
  return file_material == kNoMaterial ? default_material : file_material;
}

bool counts_agree(const aiScene& scene, const Raw3ds& raw, const std::vector<uint32_t>& file_mesh,
                  uint32_t default_material) {
  std::vector<size_t> placed(raw.meshes.size(), 0);
  for (uint32_t i = 0; i < scene.mNumMeshes; ++i) {
    const RawMesh& mesh = raw.meshes[file_mesh[i]];
    const uint32_t p = scene.mMeshes[i]->mMaterialIndex;
    const auto expected =
        std::count_if(mesh.materials.begin(), mesh.materials.end(),
                      [&](uint32_t m) { return final_material(m, default_material) == p; });
    if (static_cast<size_t>(expected) != scene.mMeshes[i]->mNumFaces) return false;
    placed[file_mesh[i]] += scene.mMeshes[i]->mNumFaces;
  }
  for (size_t k = 0; k < raw.meshes.size(); ++k) {
    if (placed[k] != 0 && placed[k] != raw.meshes[k].materials.size()) return false;
  }
  return true;
}

std::optional<uint32_t> find_default_material(const aiScene& scene, const Raw3ds& raw,
                                              const std::vector<uint32_t>& file_mesh) {
  for (uint32_t d = 0; d < scene.mNumMaterials; ++d) {
    if (counts_agree(scene, raw, file_mesh, d)) return d;
  }
  return std::nullopt;
}

SourceMap match_meshes(const aiScene& scene, const Raw3ds& raw) {
  SourceMap map;
  for (uint32_t i = 0; i < scene.mNumMeshes; ++i) {
    const std::optional<uint32_t> k = file_mesh_index(*scene.mMeshes[i], raw.meshes.size());
    map.file_mesh.push_back(k.value_or(0));
    if (!k) return SourceMap{false, {}, {}};
  }
  const bool same_materials = scene.mNumMaterials == raw.materials.size() ||
                              scene.mNumMaterials == raw.materials.size() + 1;
  const std::optional<uint32_t> default_material =
      same_materials ? find_default_material(scene, raw, map.file_mesh) : std::nullopt;
  if (!default_material) return SourceMap{false, {}, {}};
  for (uint32_t i = 0; i < scene.mNumMeshes; ++i) {
    const RawMesh& mesh = raw.meshes[map.file_mesh[i]];
    std::vector<uint32_t> faces;
    for (uint32_t f = 0; f < mesh.materials.size(); ++f) {
      if (final_material(mesh.materials[f], *default_material) ==
          scene.mMeshes[i]->mMaterialIndex) {
        faces.push_back(f);
      }
    }
    map.file_faces.push_back(std::move(faces));
  }
  map.matched = true;
  return map;
}

// ---------------------------------------------------------------------------
// Materials, lights, cameras.

std::string trim_trailing_spaces(std::string name) {
  name.erase(std::find_if_not(name.rbegin(), name.rend(), [](char c) { return c == ' '; }).base(),
             name.end());
  return name;
}

glm::vec3 to_vec3(const aiColor3D& c) {
  return {c.r, c.g, c.b};
}
glm::vec3 to_vec3(const aiVector3D& v) {
  return {v.x, v.y, v.z};
}

std::string in_quotes(const std::string& name) {
  return "'" + name + "'";
}

Material convert_material(const aiMaterial& source, const RawMaterial* raw, const std::string& file,
                          LoadReport& report) {
  Material material;
  aiString name;
  source.Get(AI_MATKEY_NAME, name);
  material.name = trim_trailing_spaces(name.C_Str());
  aiColor3D colour(0.0f, 0.0f, 0.0f);
  if (source.Get(AI_MATKEY_COLOR_DIFFUSE, colour) == AI_SUCCESS) material.diffuse = to_vec3(colour);
  colour = aiColor3D(0.0f, 0.0f, 0.0f);
  source.Get(AI_MATKEY_COLOR_SPECULAR, colour);
  // Without a strength chunk the strength is 0, as 3ds Max and lib3ds default it.
  const float strength = raw && raw->strength_percent ? *raw->strength_percent / 100.0f : 0.0f;
  material.specular = to_vec3(colour) * strength;
  if (raw && raw->glossiness_percent) {
    material.exponent = kExponentPerGlossPercent * *raw->glossiness_percent;
  }
  aiString texture;
  if (source.Get(AI_MATKEY_TEXTURE(aiTextureType_DIFFUSE, 0), texture) == AI_SUCCESS) {
    material.texture_file = texture.C_Str();
  }
  float opacity = 1.0f;
  if (source.Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS && opacity < 1.0f) {
    report.warnings.push_back(
        file + ": material " + in_quotes(material.name) +
        ": 3DS transparency is not supported (use refraction= in the config)");
  }
  return material;
}

// What assimp gives faces without a material.
Material default_material() {
  Material material;
  material.name = "%%%DEFAULT";
  material.diffuse = glm::vec3(0.3f);
  return material;
}

void convert_materials(const aiScene& source, const Raw3ds& raw, const std::string& file,
                       Scene& scene, LoadReport& report) {
  // assimp keeps the file's materials in order and may append its default one.
  const bool raw_matches = source.mNumMaterials >= raw.materials.size();
  for (uint32_t i = 0; i < source.mNumMaterials; ++i) {
    const RawMaterial* r = raw_matches && i < raw.materials.size() ? &raw.materials[i] : nullptr;
    scene.materials.push_back(convert_material(*source.mMaterials[i], r, file, report));
  }
}

// assimp keeps a light's position as stored in the file (its keyframer node
// repeats it as a translation, which is not applied again here).
void convert_lights(const aiScene& source, const std::string& file, Scene& scene,
                    LoadReport& report) {
  for (uint32_t i = 0; i < source.mNumLights; ++i) {
    const aiLight& light = *source.mLights[i];
    const std::string name = trim_trailing_spaces(light.mName.C_Str());
    if (light.mType != aiLightSource_POINT) {
      report.warnings.push_back(file + ": light " + in_quotes(name) +
                                " left out: only omni lights are supported, not spot lights");
      continue;
    }
    PointLight point;
    point.name = name;
    point.position = to_vec3(light.mPosition);
    point.intensity = to_vec3(light.mColorDiffuse);  // colour x multiplier
    scene.lights.push_back(point);
  }
}

bool is_finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

std::optional<Camera> convert_camera(const RawCamera& raw, const std::string& file,
                                     LoadReport& report) {
  Camera camera;
  camera.name = trim_trailing_spaces(raw.name);
  const std::string what = file + ": camera " + in_quotes(camera.name);
  if (!is_finite(raw.position) || !is_finite(raw.target)) {
    throw InputError(what + ": non-finite position or target");
  }
  camera.position = raw.position;
  camera.target = raw.target;
  camera.fov_axis = FovAxis::kHorizontal;
  if (std::isfinite(raw.lens_mm) && raw.lens_mm > 0.0f) {
    camera.fov_degrees = glm::degrees(2.0f * std::atan(kHalfFilmWidthMm / raw.lens_mm));
  } else {
    camera.fov_degrees = kFallbackHorizontalFov;
    report.warnings.push_back(what + ": lens " + std::to_string(raw.lens_mm) +
                              " mm unusable, horizontal FOV 45 degrees assumed");
  }
  if (raw.roll_degrees != 0.0f) {
    report.warnings.push_back(what + ": roll " + std::to_string(raw.roll_degrees) +
                              " degrees ignored, up is +Z");
  }
  const glm::vec3 view = camera.target - camera.position;
  if (!(glm::length(view) > 0.0f)) {
    report.warnings.push_back(what + " left out: its target equals its position");
    return std::nullopt;
  }
  if (!(glm::length(glm::cross(glm::normalize(view), camera.up)) > 1e-6f)) {
    camera.up = glm::vec3(0.0f, 1.0f, 0.0f);
    report.warnings.push_back(what + ": looks along Z, up +Y used instead of +Z");
  }
  return camera;
}

// ---------------------------------------------------------------------------
// Geometry: placed copies of the file's meshes, in scene space.
//
// 3DS stores mesh vertices in world space, where 3ds Max showed them when the
// file was saved, and a keyframer node places a copy (several nodes:
// instances). assimp moves the vertices into the first node's local space and
// puts the node transforms on its nodes, but in some files that does not bring
// them back where they were (chess-mattclara: pivots; qtilluminarium/tpot: a
// rotation key with a zero axis, which assimp reads as a turn about Y;
// lightsprint/Jessie_HD). So a copy that no keyframer track animates (whose
// stored vertices are also where Max shows it at frame 0) takes the stored
// vertices, and further copies of its mesh take them through assimp's
// transform of the copy relative to the first copy. A copy that an animated
// track moves keeps assimp's frame-0 placement: the stored vertices show the
// frame the file was saved at.
//
// The root node carries assimp's Z-up -> Y-up rotation (and 1 / master scale):
// transforms start below it, so that scene space is the file's own.

// One placed copy of one file mesh: a node and the submeshes it holds of it.
struct Placement {
  aiMatrix4x4 node_to_scene;  // assimp's node transforms below the root
  bool animated = false;      // moved by a keyframer track with several keys
  std::string node_name;
  uint32_t file_mesh = 0;
  std::vector<uint32_t> submeshes;
  bool from_stored = false;  // corners are to_scene x stored vertex, else x assimp's vertex
  aiMatrix4x4 to_scene;
};

std::unordered_set<std::string> animated_node_names(const aiScene& scene) {
  std::unordered_set<std::string> names;
  for (uint32_t a = 0; a < scene.mNumAnimations; ++a) {
    const aiAnimation& animation = *scene.mAnimations[a];
    for (uint32_t c = 0; c < animation.mNumChannels; ++c) {
      names.insert(animation.mChannels[c]->mNodeName.C_Str());
    }
  }
  return names;
}

// assimp names further copies "<name>_inst_<n>" but their tracks "<name>".
bool has_track(const std::unordered_set<std::string>& animated, const std::string& node_name) {
  if (animated.count(node_name)) return true;
  const size_t suffix = node_name.rfind("_inst_");
  return suffix != std::string::npos && animated.count(node_name.substr(0, suffix));
}

struct PlacementWalk {
  const SourceMap& map;
  const std::unordered_set<std::string>& animated;
  std::vector<Placement> placements;
};

void collect_placements(const aiNode& node, const aiMatrix4x4& parent, bool parent_animated,
                        PlacementWalk& walk) {
  const aiMatrix4x4 to_scene = parent * node.mTransformation;
  const bool animated = parent_animated || has_track(walk.animated, node.mName.C_Str());
  std::vector<Placement>& out = walk.placements;
  const size_t first = out.size();
  for (uint32_t i = 0; i < node.mNumMeshes; ++i) {
    const uint32_t submesh = node.mMeshes[i];
    // Unmatched, every submesh is its own object.
    const uint32_t file_mesh = walk.map.matched ? walk.map.file_mesh[submesh] : submesh;
    auto same_mesh = [&](const Placement& p) { return p.file_mesh == file_mesh; };
    auto it = std::find_if(out.begin() + first, out.end(), same_mesh);
    if (it == out.end()) {
      Placement placement;
      placement.node_to_scene = placement.to_scene = to_scene;
      placement.animated = animated;
      placement.node_name = node.mName.C_Str();
      placement.file_mesh = file_mesh;
      out.push_back(std::move(placement));
      it = out.end() - 1;
    }
    it->submeshes.push_back(submesh);
  }
  for (uint32_t i = 0; i < node.mNumChildren; ++i) {
    collect_placements(*node.mChildren[i], to_scene, animated, walk);
  }
}

std::vector<Placement> placements_below_root(const aiScene& scene, const SourceMap& map) {
  const std::unordered_set<std::string> animated = animated_node_names(scene);
  PlacementWalk walk{map, animated, {}};
  const aiNode& root = *scene.mRootNode;
  for (uint32_t i = 0; i < root.mNumChildren; ++i) {
    collect_placements(*root.mChildren[i], aiMatrix4x4(), false, walk);
  }
  return std::move(walk.placements);
}

// Sets from_stored and to_scene as the section comment explains.
void choose_corner_sources(std::vector<Placement>& placements, const SourceMap& map,
                           const Raw3ds& raw) {
  if (!map.matched) return;
  std::vector<const Placement*> first_copy(raw.meshes.size(), nullptr);
  for (const Placement& p : placements) {
    if (!first_copy[p.file_mesh]) first_copy[p.file_mesh] = &p;
  }
  for (Placement& p : placements) {
    const Placement& first = *first_copy[p.file_mesh];
    const float determinant = first.node_to_scene.Determinant();
    if (p.animated || first.animated || raw.meshes[p.file_mesh].vertices.empty() ||
        !(std::abs(determinant) > 0.0f) || !std::isfinite(determinant)) {
      continue;
    }
    p.from_stored = true;
    p.to_scene = p.node_to_scene * aiMatrix4x4(first.node_to_scene).Inverse();
  }
}

struct Triangle {
  glm::vec3 corner[3];
  glm::vec2 uv[3];
  glm::vec3 area_normal;  // (v1 - v0) x (v2 - v0)
  glm::vec3 normal;
  uint32_t smoothing_group = 0;
  uint32_t material = 0;
};

// The bits of a float, so that positions can be compared and hashed exactly.
struct VertexKey {
  uint32_t bits[8];
  bool operator==(const VertexKey& other) const {
    return std::equal(std::begin(bits), std::end(bits), std::begin(other.bits));
  }
};

struct VertexKeyHash {
  size_t operator()(const VertexKey& key) const {
    size_t hash = 0;
    for (uint32_t b : key.bits) hash = hash * 0x9E3779B97F4A7C15ull + b;
    return hash;
  }
};

VertexKey make_key(const glm::vec3& position, const glm::vec3& normal, const glm::vec2& uv) {
  return {{std::bit_cast<uint32_t>(position.x), std::bit_cast<uint32_t>(position.y),
           std::bit_cast<uint32_t>(position.z), std::bit_cast<uint32_t>(normal.x),
           std::bit_cast<uint32_t>(normal.y), std::bit_cast<uint32_t>(normal.z),
           std::bit_cast<uint32_t>(uv.x), std::bit_cast<uint32_t>(uv.y)}};
}

struct BuildContext {
  const aiScene& source;
  const Raw3ds& raw;
  const SourceMap& map;
  const std::string& file;
  bool want_texcoords = false;
  size_t degenerate_faces = 0;
};

glm::vec3 transform(const aiMatrix4x4& m, const aiVector3D& v) {
  return to_vec3(m * v);
}
glm::vec3 transform(const aiMatrix4x4& m, const glm::vec3& v) {
  return transform(m, aiVector3D(v.x, v.y, v.z));
}

// Corner c of face f of a submesh, in scene space.
glm::vec3 corner_position(const Placement& placement, uint32_t submesh, uint32_t f, uint32_t c,
                          const BuildContext& context) {
  if (placement.from_stored) {
    const RawMesh& raw = context.raw.meshes[placement.file_mesh];
    const uint16_t stored = raw.corners[context.map.file_faces[submesh][f]][c];
    // assimp clamps an index past the vertex list to its last vertex.
    return transform(placement.to_scene,
                     raw.vertices[std::min<size_t>(stored, raw.vertices.size() - 1)]);
  }
  const aiMesh& mesh = *context.source.mMeshes[submesh];
  return transform(placement.to_scene, mesh.mVertices[mesh.mFaces[f].mIndices[c]]);
}

float determinant3(const aiMatrix4x4& m) {
  return m.a1 * (m.b2 * m.c3 - m.b3 * m.c2) - m.a2 * (m.b1 * m.c3 - m.b3 * m.c1) +
         m.a3 * (m.b1 * m.c2 - m.b2 * m.c1);
}

std::string object_name(const Placement& placement, const BuildContext& context) {
  if (context.map.matched)
    return trim_trailing_spaces(context.raw.meshes[placement.file_mesh].name);
  return trim_trailing_spaces(placement.node_name);
}

void check_face(const aiMesh& mesh, const aiFace& face, const std::string& what) {
  if (face.mNumIndices != 3) {
    throw InputError(what + ": a face with " + std::to_string(face.mNumIndices) + " corners");
  }
  for (uint32_t c = 0; c < 3; ++c) {
    if (face.mIndices[c] >= mesh.mNumVertices)
      throw InputError(what + ": vertex index out of range");
  }
}

// Face f of a submesh in scene space, or nothing if it is degenerate (zero
// area or a non-finite normal). A mirroring transform turns the winding;
// swapping two corners keeps the geometric normal on the side it had.
std::optional<Triangle> place_face(const Placement& placement, uint32_t submesh, uint32_t f,
                                   bool mirrored, const BuildContext& context,
                                   const std::string& what) {
  const aiMesh& mesh = *context.source.mMeshes[submesh];
  const aiFace& face = mesh.mFaces[f];
  check_face(mesh, face, what);
  const aiVector3D* uvs = context.want_texcoords ? mesh.mTextureCoords[0] : nullptr;
  Triangle t;
  for (uint32_t c = 0; c < 3; ++c) {
    const uint32_t source_corner = mirrored && c ? 3 - c : c;
    t.corner[c] = corner_position(placement, submesh, f, source_corner, context);
    if (!is_finite(t.corner[c])) throw InputError(what + ": non-finite vertex coordinates");
    const uint32_t index = face.mIndices[source_corner];
    t.uv[c] = uvs ? glm::vec2(uvs[index].x, uvs[index].y) : glm::vec2(0.0f);
  }
  t.area_normal = glm::cross(t.corner[1] - t.corner[0], t.corner[2] - t.corner[0]);
  const float length = glm::length(t.area_normal);
  if (!(length > 0.0f) || !std::isfinite(length)) return std::nullopt;
  t.normal = t.area_normal / length;
  if (!is_finite(t.normal)) return std::nullopt;
  if (context.map.matched) {
    const uint32_t file_face = context.map.file_faces[submesh][f];
    t.smoothing_group = context.raw.meshes[placement.file_mesh].smoothing_groups[file_face];
  }
  t.material = mesh.mMaterialIndex;
  return t;
}

// A placement's triangles in scene space, degenerate ones counted and left out.
std::vector<Triangle> place_triangles(const Placement& placement, const std::string& object_name,
                                      BuildContext& context) {
  const std::string what = context.file + ": object " + in_quotes(object_name);
  const bool mirrored = determinant3(placement.to_scene) < 0.0f;
  std::vector<Triangle> triangles;
  for (uint32_t submesh : placement.submeshes) {
    for (uint32_t f = 0; f < context.source.mMeshes[submesh]->mNumFaces; ++f) {
      if (std::optional<Triangle> t = place_face(placement, submesh, f, mirrored, context, what)) {
        triangles.push_back(*t);
      } else {
        ++context.degenerate_faces;
      }
    }
  }
  return triangles;
}

// The largest distance between where assimp's keyframer placement puts a
// corner and where the file stores it.
float placement_deviation(const Placement& placement, const BuildContext& context) {
  const RawMesh& raw = context.raw.meshes[placement.file_mesh];
  float deviation = 0.0f;
  for (uint32_t submesh : placement.submeshes) {
    const aiMesh& mesh = *context.source.mMeshes[submesh];
    const std::vector<uint32_t>& file_faces = context.map.file_faces[submesh];
    for (uint32_t f = 0; f < mesh.mNumFaces && f < file_faces.size(); ++f) {
      const aiFace& face = mesh.mFaces[f];
      for (uint32_t c = 0; c < 3 && c < face.mNumIndices; ++c) {
        const uint16_t stored = raw.corners[file_faces[f]][c];
        if (stored >= raw.vertices.size() || face.mIndices[c] >= mesh.mNumVertices) continue;
        const glm::vec3 placed =
            transform(placement.node_to_scene, mesh.mVertices[face.mIndices[c]]);
        deviation = std::max(deviation, glm::length(placed - raw.vertices[stored]));
      }
    }
  }
  return deviation;
}

float stored_size(const RawMesh& mesh) {
  if (mesh.vertices.empty()) return 0.0f;
  glm::vec3 low = mesh.vertices.front(), high = low;
  for (const glm::vec3& v : mesh.vertices) {
    low = glm::min(low, v);
    high = glm::max(high, v);
  }
  return glm::length(high - low);
}

// An animated object placed once is shown as at frame 0; the user should know
// when that is not where the file stores it (saved at another frame, or a
// keyframer assimp misreads).
void warn_displaced_objects(const std::vector<Placement>& placements, const BuildContext& context,
                            LoadReport& report) {
  if (!context.map.matched) return;
  std::vector<uint32_t> copies(context.raw.meshes.size(), 0);
  for (const Placement& p : placements) ++copies[p.file_mesh];
  std::string list;
  size_t count = 0;
  for (const Placement& p : placements) {
    if (copies[p.file_mesh] != 1 || p.from_stored) continue;
    const float deviation = placement_deviation(p, context);
    const float size = stored_size(context.raw.meshes[p.file_mesh]);
    if (!(deviation > kPlacementTolerance * size + kPlacementTolerance)) continue;
    if (++count <= kMaxNamesInWarning) {
      list += " " + in_quotes(object_name(p, context)) + " (by " + std::to_string(deviation) + ")";
    }
  }
  if (count == 0) return;
  report.warnings.push_back(context.file + ": " + std::to_string(count) +
                            " animated objects are shown as at frame 0, away from their stored "
                            "vertices:" +
                            list + (count > kMaxNamesInWarning ? " ..." : ""));
}

VertexKey position_key(const glm::vec3& position) {
  return make_key(position, glm::vec3(0.0f), glm::vec2(0.0f));
}

// Per corner of every smooth triangle: the area-weighted mean of the normals of
// the object's smooth triangles at that position that share a group bit.
// Flat (group 0) triangles take no part, unlike in assimp.
std::vector<glm::vec3> smooth_corner_normals(const std::vector<Triangle>& triangles) {
  std::unordered_map<VertexKey, std::vector<uint32_t>, VertexKeyHash> at_position;
  for (uint32_t t = 0; t < triangles.size(); ++t) {
    if (triangles[t].smoothing_group == 0) continue;
    for (const glm::vec3& corner : triangles[t].corner)
      at_position[position_key(corner)].push_back(t);
  }
  std::vector<glm::vec3> normals(triangles.size() * 3);
  for (uint32_t t = 0; t < triangles.size(); ++t) {
    const Triangle& triangle = triangles[t];
    for (int c = 0; c < 3; ++c) {
      glm::vec3& normal = normals[3 * t + c];
      normal = triangle.normal;
      if (triangle.smoothing_group == 0) continue;
      glm::vec3 sum(0.0f);
      for (uint32_t other : at_position[position_key(triangle.corner[c])]) {
        if (triangles[other].smoothing_group & triangle.smoothing_group) {
          sum += triangles[other].area_normal;
        }
      }
      const float length = glm::length(sum);
      if (length > 0.0f && std::isfinite(length)) normal = sum / length;
    }
  }
  return normals;
}

// Appends one object. Its corners share a vertex when position, uv and (for
// smooth faces) normal agree; a vertex only flat faces use carries the normal
// of the first of them.
void append_object(const std::string& name, const std::vector<Triangle>& triangles,
                   BuildContext& context, Scene& scene) {
  const std::vector<glm::vec3> corner_normals = smooth_corner_normals(triangles);
  std::unordered_map<VertexKey, uint32_t, VertexKeyHash> vertex_of;
  Object object{name, static_cast<uint32_t>(scene.faces.size()),
                static_cast<uint32_t>(triangles.size())};
  for (uint32_t t = 0; t < triangles.size(); ++t) {
    const Triangle& triangle = triangles[t];
    const bool smooth = triangle.smoothing_group != 0;
    glm::uvec3 face;
    for (int c = 0; c < 3; ++c) {
      const glm::vec3& normal = corner_normals[3 * t + c];
      const VertexKey key =
          make_key(triangle.corner[c], smooth ? normal : glm::vec3(0.0f), triangle.uv[c]);
      const auto [it, added] =
          vertex_of.try_emplace(key, static_cast<uint32_t>(scene.vertices.size()));
      if (added) {
        scene.vertices.push_back(triangle.corner[c]);
        scene.vertex_normals.push_back(normal);
        if (context.want_texcoords) scene.texcoords.push_back(triangle.uv[c]);
      }
      face[c] = it->second;
    }
    scene.faces.push_back(face);
    scene.face_normals.push_back(triangle.normal);
    scene.face_materials.push_back(triangle.material);
    scene.face_smooth.push_back(smooth ? 1 : 0);
  }
  scene.objects.push_back(object);
}

void warn_unplaced_meshes(const std::vector<Placement>& placements, const BuildContext& context,
                          LoadReport& report) {
  if (!context.map.matched) return;
  std::vector<bool> placed(context.raw.meshes.size(), false);
  for (const Placement& p : placements) placed[p.file_mesh] = true;
  std::vector<bool> has_submesh(context.raw.meshes.size(), false);
  for (uint32_t k : context.map.file_mesh) has_submesh[k] = true;
  std::string names;
  for (size_t k = 0; k < placed.size(); ++k) {
    if (has_submesh[k] && !placed[k]) names += " " + in_quotes(context.raw.meshes[k].name);
  }
  if (!names.empty()) {
    report.warnings.push_back(context.file +
                              ": objects no keyframer node places, left out:" + names);
  }
}

void build_geometry(BuildContext& context, Scene& scene, LoadReport& report) {
  std::vector<Placement> placements = placements_below_root(context.source, context.map);
  choose_corner_sources(placements, context.map, context.raw);
  warn_unplaced_meshes(placements, context, report);
  warn_displaced_objects(placements, context, report);
  for (const Placement& placement : placements) {
    const std::string name = object_name(placement, context);
    const std::vector<Triangle> triangles = place_triangles(placement, name, context);
    if (!triangles.empty()) append_object(name, triangles, context, scene);
  }
  // A scene that does not use a feature carries nothing for it.
  if (std::none_of(scene.face_smooth.begin(), scene.face_smooth.end(),
                   [](uint8_t s) { return s; })) {
    scene.face_smooth.clear();
    scene.vertex_normals.clear();
  }
  if (context.degenerate_faces > 0) {
    report.warnings.push_back(context.file + ": " + std::to_string(context.degenerate_faces) +
                              " degenerate faces (zero area) dropped");
  }
}

std::vector<uint8_t> read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open: " + std::strerror(errno));
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path.string() + ": cannot read");
  return bytes;
}

Scene build_scene(const aiScene& source, const Raw3ds& raw, const std::string& file,
                  LoadReport& report) {
  Scene scene;
  convert_materials(source, raw, file, scene, report);
  if (scene.materials.empty()) scene.materials.push_back(default_material());
  const SourceMap map = match_meshes(source, raw);
  if (!map.matched) {
    report.warnings.push_back(file + ": could not match assimp's meshes to the file's" +
                              (raw.problem.empty() ? "" : " (" + raw.problem + ")") +
                              "; all faces are shaded flat and objects take node names");
  }
  BuildContext context{source, raw, map, file};
  context.want_texcoords = std::any_of(scene.materials.begin(), scene.materials.end(),
                                       [](const Material& m) { return !m.texture_file.empty(); });
  build_geometry(context, scene, report);
  if (scene.faces.empty()) throw InputError(file + ": no usable triangles");
  convert_lights(source, file, scene, report);
  for (const RawCamera& raw_camera : raw.cameras) {
    if (std::optional<Camera> camera = convert_camera(raw_camera, file, report)) {
      scene.cameras.push_back(*camera);
    }
  }
  scene.active_camera = scene.cameras.empty() ? -1 : 0;
  return scene;
}

// ---------------------------------------------------------------------------
// The initial camera.

constexpr float kFramingFovDegrees = 45.0f;
constexpr float kFramingElevationDegrees = 30.0f;

float vertical_fov(const Camera& camera, float aspect) {
  if (camera.fov_axis == FovAxis::kVertical) return camera.fov_degrees;
  const float half = glm::radians(camera.fov_degrees) * 0.5f;
  return glm::degrees(2.0f * std::atan(std::tan(half) / aspect));
}

CameraView frame_bounding_box(const Scene& scene, float aspect) {
  CameraView frame;
  frame.vertical_fov_degrees = kFramingFovDegrees;
  if (scene.vertices.empty()) return frame;
  glm::vec3 low = scene.vertices.front(), high = low;
  for (const glm::vec3& v : scene.vertices) {
    low = glm::min(low, v);
    high = glm::max(high, v);
  }
  const glm::vec3 centre = 0.5f * (low + high);
  float radius = 0.5f * glm::length(high - low);
  if (!(radius > 0.0f)) radius = 1.0f;
  // The bounding sphere fits the narrower of the two FOVs.
  const float half_vertical = glm::radians(kFramingFovDegrees) * 0.5f;
  const float half_horizontal = std::atan(std::tan(half_vertical) * aspect);
  const float distance = radius / std::sin(std::min(half_vertical, half_horizontal));
  const float elevation = glm::radians(kFramingElevationDegrees);
  const glm::vec3 towards_camera(0.0f, -std::cos(elevation), std::sin(elevation));
  frame.position = centre + distance * towards_camera;
  frame.target = centre;
  frame.up = glm::vec3(0.0f, 0.0f, 1.0f);
  return frame;
}

}  // namespace

Scene load_3ds(const std::filesystem::path& model, LoadReport& report) {
  const std::string file = model.string();
  const std::vector<uint8_t> bytes = read_file(model);
  if (bytes.empty()) throw InputError(file + ": empty file (0 bytes), not a 3DS model");
  const Raw3ds raw = read_raw_3ds(bytes);
  Assimp::Importer importer;
  const aiScene* source = import_with_assimp(importer, bytes, raw, file, report);
  return build_scene(*source, raw, file, report);
}

Scene load_scene(const std::filesystem::path& model, const std::filesystem::path* config,
                 LoadReport& report) {
  Scene scene = load_3ds(model, report);
  if (config) apply_config_file(scene, *config);
  finalize_scene(scene, report);
  load_textures(scene, model.parent_path(), report);
  return scene;
}

CameraView initial_camera(const Scene& scene, uint32_t width, uint32_t height) {
  if (width == 0 || height == 0) throw InputError("image size must not be zero");
  const float aspect = static_cast<float>(width) / static_cast<float>(height);
  if (scene.active_camera < 0 ||
      scene.active_camera >= static_cast<int64_t>(scene.cameras.size())) {
    return frame_bounding_box(scene, aspect);
  }
  const Camera& camera = scene.cameras[scene.active_camera];
  return {camera.position, camera.target, camera.up, vertical_fov(camera, aspect)};
}

}  // namespace dtracer
