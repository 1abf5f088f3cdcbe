// dtracer_export SCENE.3ds [CONFIG] OUT_DIR [W H]: writes the scene exactly as
// dtracer's client receives it, for a peer renderer (bench/peer/mitsuba_peer.py)
// to render the identical scene:
// - one binary PLY per group of faces that one peer shape can carry: same
//   material, same emitter, same shading (flat or smooth) and whether the
//   faces look up the material's texture. Vertices are per corner (3 per
//   face), so a smooth face's PLY carries dtracer's vertex normals at its
//   corners (nx ny nz) and a textured face's its UVs (u v), as stored;
// - each texture's texels as dtracer's client holds them: linear RGB float32,
//   little-endian, row-major from the image's top row (textureK.f32);
// - scene.json: camera, materials, point lights, meshes, textures, and the
//   texture lookup dtracer uses (core/render/texture.h).
// A face dtracer shades flat although it is in a smoothing group (all its
// corner normals are zero) is exported flat. What the export cannot state
// exactly is refused with an error naming the feature.
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <vector>

#include "core/loader/scene_loader.h"
#include "core/render/area_lights.h"
#include "core/util/srgb.h"

namespace dtracer {
namespace {

// What one exported shape shares. Emitters reflect nothing: they are flat and
// untextured whatever their material says.
struct GroupKey {
  uint32_t material = 0;
  int64_t light = -1;  // area light index, -1 for a surface that does not emit
  bool smooth = false;
  bool textured = false;
  auto operator<=>(const GroupKey&) const = default;
};

// Mirrors make_surface_hit (core/render/surface.h): a smooth face falls back
// to its geometric normal where the interpolated normal has no length, which
// is everywhere on the face when all three corner normals are zero. The peer
// normalises vertex normals when it loads them, so they must be unit already
// (finalize_scene has refused non-finite ones).
bool shaded_smooth(const Scene& scene, uint32_t f) {
  if (scene.face_smooth.empty() || scene.face_smooth[f] == 0) return false;
  int zero = 0;
  for (int k = 0; k < 3; ++k) {
    const glm::vec3& n = scene.vertex_normals[scene.faces[f][k]];
    zero += n == glm::vec3(0.0f);
    if (n != glm::vec3(0.0f) && std::fabs(glm::length(n) - 1.0f) > 1e-5f)
      throw std::runtime_error(
          "face " + std::to_string(f) + ": smooth shading with a vertex normal of length " +
          std::to_string(glm::length(n)) + " is not exported (the peer normalises vertex normals)");
  }
  if (zero == 3) return false;
  if (zero > 0)
    throw std::runtime_error("face " + std::to_string(f) +
                             ": smooth shading with a zero vertex normal at one corner is not "
                             "exported (the peer cannot normalise it)");
  return true;
}

void write_ply(const std::filesystem::path& path, const Scene& scene, const GroupKey& key,
               const std::vector<uint32_t>& faces) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << faces.size() * 3
      << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (key.smooth) out << "property float nx\nproperty float ny\nproperty float nz\n";
  if (key.textured) out << "property float u\nproperty float v\n";
  out << "element face " << faces.size()
      << "\nproperty list uchar int vertex_indices\nend_header\n";
  auto put = [&out](const auto& value) {
    out.write(reinterpret_cast<const char*>(&value), sizeof value);
  };
  for (uint32_t f : faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = scene.faces[f][k];
      put(scene.vertices[v]);
      if (key.smooth) put(scene.vertex_normals[v]);
      if (key.textured) put(scene.texcoords[v]);
    }
  }
  for (uint32_t i = 0; i < faces.size(); ++i) {
    put(uint8_t{3});
    put(int32_t(3 * i));
    put(int32_t(3 * i + 1));
    put(int32_t(3 * i + 2));
  }
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

// An 8-bit map is held as its sRGB bytes and decoded per lookup (core/render/texture.cpp):
// its texels are written decoded, with the same table, so both kinds export alike.
void write_texels(const std::filesystem::path& path, const Texture& texture) {
  std::vector<float> decoded;
  if (texture.is_8bit()) {
    decoded.reserve(texture.srgb8.size());
    for (uint8_t byte : texture.srgb8) decoded.push_back(kSrgb8ToLinear[byte]);
  }
  const std::vector<float>& rgb = texture.is_8bit() ? decoded : texture.rgb;
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(rgb.data()),
            static_cast<std::streamsize>(rgb.size() * sizeof(float)));
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

std::string vec(const glm::vec3& v) {
  std::ostringstream s;
  s.precision(9);
  s << "[" << v.x << ", " << v.y << ", " << v.z << "]";
  return s.str();
}

// JSON string literal: names come from 3DS files and may hold anything.
std::string quoted(const std::string& text) {
  std::ostringstream s;
  s << '"';
  for (unsigned char c : text) {
    if (c == '"' || c == '\\') {
      s << '\\' << c;
    } else if (c < 0x20 || c >= 0x7f) {
      s << "\\u00"
        << "0123456789abcdef"[c >> 4] << "0123456789abcdef"[c & 15];
    } else {
      s << c;
    }
  }
  s << '"';
  return s.str();
}

int run(int argc, char** argv) {
  // SCENE [CONFIG] OUT [W H]: with a config 3 or 5 words, without 2 or 4.
  const int words = argc - 1;
  if (words < 2 || words > 5) {
    std::cerr << "usage: dtracer_export SCENE.3ds [CONFIG] OUT_DIR [W H]\n";
    return 2;
  }
  const bool has_config = words % 2 == 1;
  const std::filesystem::path model = argv[1];
  const std::filesystem::path config = has_config ? argv[2] : "";
  const std::filesystem::path out_dir = argv[has_config ? 3 : 2];
  const bool has_size = words >= 4;
  const uint32_t width = has_size ? std::stoul(argv[argc - 2]) : 320;
  const uint32_t height = has_size ? std::stoul(argv[argc - 1]) : 240;
  LoadReport report;
  const Scene scene = load_scene(model, has_config ? &config : nullptr, report);
  for (const std::string& warning : report.warnings) std::cerr << "warning: " << warning << "\n";
  const AreaLights lights(scene);
  std::filesystem::create_directories(out_dir);
  std::map<GroupKey, std::vector<uint32_t>> groups;
  for (uint32_t f = 0; f < scene.faces.size(); ++f) {
    GroupKey key{scene.face_materials[f]};
    if (lights.emits(f)) {
      key.light = lights.light_of(f);
    } else {
      key.smooth = shaded_smooth(scene, f);
      key.textured = scene.materials[key.material].texture >= 0;
    }
    groups[key].push_back(f);
  }
  const CameraView camera = initial_camera(scene, width, height);
  std::ofstream json(out_dir / "scene.json");
  json.precision(9);
  json << "{\n  \"width\": " << width << ", \"height\": " << height << ",\n  \"camera\": {"
       << "\"position\": " << vec(camera.position) << ", \"target\": " << vec(camera.target)
       << ", \"up\": " << vec(camera.up) << ", \"vertical_fov\": " << camera.vertical_fov_degrees
       << "},\n  \"materials\": [";
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const Material& m = scene.materials[i];
    json << (i ? ",\n    " : "\n    ") << "{\"name\": " << quoted(m.name)
         << ", \"kd\": " << vec(m.diffuse) << ", \"ks\": " << vec(m.specular)
         << ", \"exponent\": " << m.exponent << ", \"reflection\": " << m.reflection
         << ", \"refraction\": " << m.refraction << ", \"ior\": " << m.ior
         << ", \"texture\": " << m.texture << "}";
  }
  json << "],\n  \"textures\": [";
  for (size_t i = 0; i < scene.textures.size(); ++i) {
    const Texture& t = scene.textures[i];
    const std::string file = "texture" + std::to_string(i) + ".f32";
    write_texels(out_dir / file, t);
    json << (i ? ",\n    " : "\n    ") << "{\"file\": \"" << file
         << "\", \"source\": " << quoted(t.file) << ", \"width\": " << t.width
         << ", \"height\": " << t.height << "}";
  }
  // The lookup of core/render/texture.cpp: kd x texel, bilinear between texel
  // centres at half-integers, repeating, v = 0 at the bottom row, no mipmaps.
  json << "],\n  \"texture_lookup\": {\"filter\": \"bilinear\", \"wrap\": \"repeat\", "
          "\"rows\": \"top first, v = 0 at the bottom row\", \"texels\": \"linear rgb float32\"},";
  json << "\n  \"point_lights\": [";
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    json << (i ? ", " : "") << "{\"position\": " << vec(scene.lights[i].position)
         << ", \"intensity\": " << vec(scene.lights[i].intensity) << "}";
  }
  json << "],\n  \"meshes\": [";
  int index = 0;
  for (const auto& [key, faces] : groups) {
    const std::string file = "mesh" + std::to_string(index) + ".ply";
    write_ply(out_dir / file, scene, key, faces);
    json << (index++ ? ",\n    " : "\n    ") << "{\"file\": \"" << file
         << "\", \"material\": " << key.material << ", \"faces\": " << faces.size()
         << ", \"smooth\": " << (key.smooth ? "true" : "false")
         << ", \"textured\": " << (key.textured ? "true" : "false");
    if (key.light >= 0) json << ", \"radiance\": " << vec(lights.emitted(faces.front()));
    json << "}";
  }
  json << "]\n}\n";
  if (!json) throw std::runtime_error((out_dir / "scene.json").string() + ": cannot write");
  std::cout << "wrote " << index << " meshes, " << scene.textures.size()
            << " textures and scene.json to " << out_dir.string() << "\n";
  return 0;
}

}  // namespace
}  // namespace dtracer

int main(int argc, char** argv) {
  try {
    return dtracer::run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "dtracer_export: " << error.what() << "\n";
    return 1;
  }
}
