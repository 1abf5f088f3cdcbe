// Scene <-> the 200..209, 211 messages of the protocol (docs/protocol.md).
// Only what a client renders with is shipped: no names, objects, cameras or
// texture file names. An optional array that is empty is not sent at all.
#pragma once

#include <cstdint>
#include <map>
#include <set>

#include "core/protocol/protocol.h"
#include "core/scene/scene.h"

namespace dtracer {

// What a client accepts from a server, checked before anything is allocated.
// The defaults hold scenes far beyond the shared ones and keep a decoded scene
// within a few GiB.
struct DecodeLimits {
  uint32_t max_vertices = 1u << 24;
  uint32_t max_faces = 1u << 24;
  uint32_t max_materials = 1u << 16;
  uint32_t max_lights = 1u << 16;  // point lights
  uint32_t max_area_lights = 1u << 16;
  uint32_t max_textures = 256;
  uint32_t max_texture_side = 16384;
  uint64_t max_texture_texels = 1ull << 24;  // W*H of one texture
  uint64_t max_total_texels = 1ull << 26;    // summed over all textures
};

// True for the messages a SceneDecoder accepts (200..209, 211).
bool is_scene_message(protocol::Code code);

// The scene's messages in code order (textures by index), INIT not included.
// Throws std::invalid_argument if a texture's rgb size is not W*H*3.
std::vector<protocol::Message> encode_scene(const Scene& scene);

// Collects scene messages in any order; each is checked on arrival (record
// size, limits, finite values, per-record ranges), and finish() checks the
// scene as a whole (indices, matching counts, required arrays) when INIT comes.
// Every problem throws protocol::ProtocolError naming the message: 502 for bad
// contents, 503 for a duplicate or a missing required array, 506 for a limit.
class SceneDecoder {
 public:
  explicit SceneDecoder(DecodeLimits limits = {});
  void accept(const protocol::Message& m);
  Scene finish();  // once; the decoder is empty afterwards

 private:
  void accept_vertices(const protocol::Message& m);
  void accept_vertex_normals(const protocol::Message& m);
  void accept_faces(const protocol::Message& m);
  void accept_face_normals(const protocol::Message& m);
  void accept_face_materials(const protocol::Message& m);
  void accept_materials(const protocol::Message& m);
  void accept_lights(const protocol::Message& m);
  void accept_area_lights(const protocol::Message& m);
  void accept_texcoords(const protocol::Message& m);
  void accept_texture(const protocol::Message& m);
  void accept_face_smooth(const protocol::Message& m);
  void check_references() const;
  void check_counts() const;
  void collect_textures();

  DecodeLimits limits_;
  Scene scene_;
  std::set<protocol::Code> received_;
  std::map<uint32_t, Texture> textures_;
  uint64_t total_texels_ = 0;
};

}  // namespace dtracer
