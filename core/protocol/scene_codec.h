// Scene <-> the 200..209, 211 messages of the protocol (docs/protocol.md).
// Only what a client renders with is shipped: no names, objects, cameras or
// texture file names. An optional array that is empty is not sent at all.
// Each payload travels packed with zstd where that pays (payload_packing.h),
// 8-bit texture maps as their bytes; a scene is named by its id, the SHA-256
// of its messages as they would be sent unpacked, so that a client which
// holds it need not receive it again (212 SCENE, 404 HAVE).
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "core/protocol/protocol.h"
#include "core/scene/scene.h"
#include "core/util/sha256.h"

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
  uint64_t max_texture_texels = 1ull << 24;    // W*H of one texture
  uint64_t max_total_texels = 1ull << 26;      // summed over all textures
  uint64_t max_area_light_faces = 1ull << 24;  // face indices summed over all area lights
};

// True for the messages a SceneDecoder accepts (200..209, 211).
bool is_scene_message(protocol::Code code);

// A scene as the server sends it: its messages in code order (textures by
// index; INIT not included), each payload packed where that pays, and its id.
struct EncodedScene {
  std::string id;  // 64 lowercase hex digits
  std::vector<protocol::Message> messages;
  uint64_t wire_bytes() const;  // lines and payloads, as sent
};
// Throws std::invalid_argument if a texture does not hold W*H*3 values.
EncodedScene encode_scene(const Scene& scene);

// What the messages of one scene decoded to, and the id of those messages
// (the SHA-256 of each one unpacked, line and payload, in the order received).
struct DecodedScene {
  Scene scene;
  std::string id;
};

// A scene's messages one after another as wire bytes (what a client's scene
// cache keeps), decoded as if they had arrived: every check of the
// SceneDecoder applies, bytes after the last whole message are refused (502),
// and the id is that of what was decoded.
DecodedScene decode_scene_recording(std::string_view bytes, DecodeLimits limits = {});

// Collects scene messages in any order; each is checked on arrival (the
// declared raw size against the limits before it is unpacked, then record
// size, limits, finite values, per-record ranges), and finish() checks the
// scene as a whole (indices, matching counts, required arrays) when INIT comes.
// Every problem throws protocol::ProtocolError naming the message: 501 for a
// bad packing or size token, 502 for bad contents (a corrupt or lying packed
// payload included), 503 for a duplicate or a missing required array, 506
// for a limit.
class SceneDecoder {
 public:
  explicit SceneDecoder(DecodeLimits limits = {});
  void accept(const protocol::Message& m);
  DecodedScene finish();  // once; the decoder is empty afterwards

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
  struct TextureHeader;
  TextureHeader check_texture_header(const protocol::Message& m) const;
  void accept_texture(const TextureHeader& header, const std::string& payload);
  void accept_face_smooth(const protocol::Message& m);
  void check_references() const;
  void check_counts() const;
  void collect_textures();

  DecodeLimits limits_;
  Scene scene_;
  std::set<protocol::Code> received_;
  std::map<uint32_t, Texture> textures_;
  uint64_t total_texels_ = 0;
  uint64_t area_light_faces_ = 0;
  Sha256 hash_;  // of the messages accepted, unpacked
};

}  // namespace dtracer
