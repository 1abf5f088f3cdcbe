// dtracer_export SCENE.3ds CONFIG OUT_DIR [W H]: writes the scene exactly as
// dtracer loaded it, for a peer renderer (bench/peer/mitsuba_peer.py) to see the
// identical triangles: one binary PLY per (material, emitter) group and a
// scene.json with the camera, materials, lights and emitted radiance.
#include <fstream>
#include <sstream>
#include <iostream>
#include <map>

#include "core/loader/scene_loader.h"
#include "core/render/area_lights.h"

namespace dtracer {
namespace {

void write_ply(const std::filesystem::path& path, const Scene& scene,
               const std::vector<uint32_t>& faces) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << faces.size() * 3
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << faces.size()
      << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (uint32_t f : faces) {
    for (int k = 0; k < 3; ++k) {
      const glm::vec3& v = scene.vertices[scene.faces[f][k]];
      out.write(reinterpret_cast<const char*>(&v), sizeof v);
    }
  }
  for (uint32_t i = 0; i < faces.size(); ++i) {
    const uint8_t three = 3;
    const int32_t index[3] = {int32_t(3 * i), int32_t(3 * i + 1), int32_t(3 * i + 2)};
    out.write(reinterpret_cast<const char*>(&three), 1);
    out.write(reinterpret_cast<const char*>(index), sizeof index);
  }
}

std::string vec(const glm::vec3& v) {
  std::ostringstream s;
  s.precision(9);
  s << "[" << v.x << ", " << v.y << ", " << v.z << "]";
  return s.str();
}

int run(int argc, char** argv) {
  if (argc != 4 && argc != 6) {
    std::cerr << "usage: dtracer_export SCENE.3ds CONFIG OUT_DIR [W H]\n";
    return 2;
  }
  const std::filesystem::path config = argv[2], out_dir = argv[3];
  const uint32_t width = argc == 6 ? std::stoul(argv[4]) : 320;
  const uint32_t height = argc == 6 ? std::stoul(argv[5]) : 240;
  LoadReport report;
  const Scene scene = load_scene(argv[1], &config, report);
  const AreaLights lights(scene);
  std::filesystem::create_directories(out_dir);
  std::map<std::pair<uint32_t, bool>, std::vector<uint32_t>> groups;
  for (uint32_t f = 0; f < scene.faces.size(); ++f) {
    groups[{scene.face_materials[f], lights.emits(f)}].push_back(f);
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
    json << (i ? ",\n    " : "\n    ") << "{\"name\": \"" << m.name << "\", \"kd\": "
         << vec(m.diffuse) << ", \"ks\": " << vec(m.specular) << ", \"exponent\": " << m.exponent
         << ", \"reflection\": " << m.reflection << ", \"refraction\": " << m.refraction
         << ", \"ior\": " << m.ior << "}";
  }
  json << "],\n  \"point_lights\": [";
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    json << (i ? ", " : "") << "{\"position\": " << vec(scene.lights[i].position)
         << ", \"intensity\": " << vec(scene.lights[i].intensity) << "}";
  }
  json << "],\n  \"meshes\": [";
  int index = 0;
  for (const auto& [key, faces] : groups) {
    const std::string file = "mesh" + std::to_string(index) + ".ply";
    write_ply(out_dir / file, scene, faces);
    json << (index++ ? ",\n    " : "\n    ") << "{\"file\": \"" << file
         << "\", \"material\": " << key.first << ", \"faces\": " << faces.size();
    if (key.second) json << ", \"radiance\": " << vec(lights.emitted(faces.front()));
    json << "}";
  }
  json << "]\n}\n";
  std::cout << "wrote " << index << " meshes and scene.json to " << out_dir << "\n";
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
