// The scene model: the flat arrays the thesis ships to its clients.
// Loading fills it, the config edits it, the protocol serializes it array by
// array, and the client builds its acceleration structure from it.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace dtracer {

// Modified Phong (SCENE-CONVENTIONS.md): kd/pi + ks (n+2)/(2 pi) cos^n(alpha),
// with the mirror fraction r and the transmission fraction t taken off first.
struct Material {
  std::string name;
  glm::vec3 diffuse{0.0f};   // kd
  glm::vec3 specular{0.0f};  // ks
  float exponent = 1.0f;     // n
  float reflection = 0.0f;   // r
  float refraction = 0.0f;   // t
  float ior = 1.0f;
  std::string texture_file;  // diffuse map named by the 3DS file; empty if none
  int32_t texture = -1;      // index into Scene::textures once loaded, -1 if none
};

struct PointLight {
  std::string name;
  glm::vec3 position{0.0f};
  glm::vec3 intensity{0.0f};  // I, W/sr per channel
};

// Every triangle of the named object(s) emits L_e = P * kd / (pi * A) from its
// front side (the side of (v1-v0)x(v2-v0)).
struct AreaLight {
  std::string name;
  float power = 0.0f;           // P, total emitted power
  std::vector<uint32_t> faces;  // the faces of every object with that name
};

enum class FovAxis : uint8_t { kVertical, kHorizontal };

struct Camera {
  std::string name;
  glm::vec3 position{0.0f};
  glm::vec3 target{0.0f, 1.0f, 0.0f};
  glm::vec3 up{0.0f, 0.0f, 1.0f};
  float fov_degrees = 45.0f;  // full angle along fov_axis
  FovAxis fov_axis = FovAxis::kVertical;
};

// A named run of faces: a 3DS object (one per placed instance).
struct Object {
  std::string name;
  uint32_t first_face = 0;
  uint32_t face_count = 0;
};

// A diffuse map, row-major from the top, width*height RGB texels. Exactly one
// of the two arrays holds them: an 8-bit map keeps its file's sRGB-encoded
// bytes (a quarter of the memory and of the wire; kSrgb8ToLinear decodes a
// byte), a map of more than 8 bits per channel (16-bit, float) keeps linear
// floats so that its precision is not crushed.
struct Texture {
  std::string file;
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> srgb8;  // sRGB-encoded bytes, width*height*3; or empty
  std::vector<float> rgb;      // linear, width*height*3; or empty
  bool is_8bit() const { return !srgb8.empty(); }
};

struct Scene {
  // Geometry, scene space (+Z up). Per-vertex arrays are either empty or as
  // long as `vertices`: a scene that does not use a feature carries nothing.
  std::vector<glm::vec3> vertices;
  std::vector<glm::vec3> vertex_normals;  // only if some face is smooth
  std::vector<glm::vec2> texcoords;       // only if some material has a texture
  std::vector<glm::uvec3> faces;          // vertex indices
  std::vector<glm::vec3> face_normals;    // unit geometric normals
  std::vector<uint32_t> face_materials;   // index into materials, per face
  std::vector<uint8_t> face_smooth;       // 1 = interpolate vertex normals; empty = all flat

  std::vector<Material> materials;
  std::vector<PointLight> lights;
  std::vector<AreaLight> area_lights;
  std::vector<Texture> textures;

  // Server-side only: not shipped to clients.
  std::vector<Object> objects;
  std::vector<Camera> cameras;
  int32_t active_camera = -1;  // index into cameras, -1: frame the bounding box
};

// Embree traces only rays whose origin lies within about +-1.8e18 of the
// origin (FLT_LARGE) and aborts on others. Every point a ray can start from
// or aim at (vertices, the camera's position, point lights) must lie within this bound
// on each axis; the loader, the scene decoder and RENDER refuse the rest.
inline constexpr float kMaxCoordinate = 1e18f;
inline bool within_coordinate_range(const glm::vec3& p) {  // false for NaN
  return std::fabs(p.x) <= kMaxCoordinate && std::fabs(p.y) <= kMaxCoordinate &&
         std::fabs(p.z) <= kMaxCoordinate;
}

// Area of face `face`, in float: the one sum that both area-light sampling and
// the checks that refuse unsamplable lights use.
inline float triangle_area(const Scene& scene, uint32_t face) {
  const glm::uvec3 f = scene.faces[face];
  const glm::vec3 a = scene.vertices[f.x], b = scene.vertices[f.y], c = scene.vertices[f.z];
  return 0.5f * glm::length(glm::cross(b - a, c - a));
}

}  // namespace dtracer
