#include "core/protocol/scene_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>

#include "core/protocol/payload_packing.h"

namespace dtracer {
namespace {

using protocol::Code;
using protocol::Message;
using protocol::ProtocolError;

// Every optional array present: smooth faces, texcoords, two textures, both
// kinds of light.
Scene full_scene() {
  Scene s;
  s.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.5f}};
  s.vertex_normals = {{0, 0, 1}, {0, 0, 1}, {0, 0.6f, 0.8f}, {0, 0, 1}};
  s.texcoords = {{0, 0}, {1, 0}, {1, 1}, {0.25f, 0.75f}};
  s.faces = {{0, 1, 2}, {0, 2, 3}};
  s.face_normals = {{0, 0, 1}, {0.1f, 0.2f, 0.97f}};
  s.face_materials = {1, 0};
  s.face_smooth = {0, 1};
  Material plain;
  plain.name = "plain";
  plain.diffuse = {0.5f, 0.25f, 0.125f};
  plain.specular = {0.1f, 0.1f, 0.1f};
  plain.exponent = 20;
  plain.reflection = 0.7f;
  plain.refraction = 0.3f;
  plain.ior = 1.5f;
  Material textured = plain;
  textured.name = "textured";
  textured.reflection = 0;
  textured.refraction = 0;
  textured.texture = 1;
  textured.texture_file = "wood.png";
  s.materials = {plain, textured};
  s.lights = {PointLight{"key", {1, 2, 3}, {10, 20, 30}}};
  s.area_lights = {AreaLight{"panel", 100, {1}}, AreaLight{"both", 2.5f, {0, 1}}};
  // A map of more than 8 bits (linear floats) and an 8-bit one (its bytes).
  s.textures = {Texture{"a.png", 2, 1, {}, {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f}},
                Texture{"wood.png", 1, 2, {255, 254, 253, 0, 1, 2}, {}}};
  s.objects = {Object{"quad", 0, 2}};  // server-only
  s.cameras = {Camera{}};              // server-only
  s.active_camera = 0;
  return s;
}

// Only the required arrays: one triangle, one material.
Scene minimal_scene() {
  Scene s;
  s.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  s.faces = {{0, 1, 2}};
  s.face_normals = {{0, 0, 1}};
  s.face_materials = {0};
  s.materials = {Material{}};
  return s;
}

// A mesh large enough for packing to pay: a w x w grid of vertices with
// flat faces and an 8-bit 64x64 map.
Scene grid_scene(uint32_t w) {
  Scene s;
  for (uint32_t y = 0; y < w; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      s.vertices.push_back({float(x), float(y), 0.01f * float((x * y) % 7)});
      s.texcoords.push_back({float(x) / float(w), float(y) / float(w)});
    }
  for (uint32_t y = 0; y + 1 < w; ++y)
    for (uint32_t x = 0; x + 1 < w; ++x) {
      const uint32_t v = y * w + x;
      for (const glm::uvec3 f :
           {glm::uvec3(v, v + 1, v + w), glm::uvec3(v + 1, v + w + 1, v + w)}) {
        s.faces.push_back(f);
        s.face_normals.push_back({0, 0, 1});
        s.face_materials.push_back(0);
      }
    }
  Material m;
  m.texture = 0;
  s.materials = {m};
  Texture t{"map.png", 64, 64, {}, {}};
  for (uint32_t i = 0; i < 64 * 64 * 3; ++i) t.srgb8.push_back(static_cast<uint8_t>(i / 3 % 64));
  s.textures = {t};
  return s;
}

std::vector<Code> codes(const std::vector<Message>& messages) {
  std::vector<Code> out;
  for (const Message& m : messages) out.push_back(m.code);
  return out;
}

// The messages as they would be sent unpacked (each payload raw).
std::vector<Message> unpacked(std::vector<Message> messages) {
  for (Message& m : messages) {
    std::string& packing = m.args[m.args.size() - 2];
    if (packing != "zstd") continue;
    m.payload = protocol::zstd_unpack(m.payload, std::stoull(m.args.back()), "test");
    packing = "raw";
  }
  return messages;
}

std::string wire(const std::vector<Message>& messages) {
  std::string bytes;
  for (const Message& m : messages) bytes += protocol::format(m);
  return bytes;
}

// Through the wire: format, parse, decode.
DecodedScene send_decoded(const std::vector<Message>& messages, DecodeLimits limits = {}) {
  protocol::MessageParser parser;
  parser.feed(wire(messages));
  SceneDecoder decoder(limits);
  while (std::optional<Message> m = parser.next()) decoder.accept(*m);
  return decoder.finish();
}
Scene send(const std::vector<Message>& messages, DecodeLimits limits = {}) {
  return send_decoded(messages, limits).scene;
}

void expect_same_shipped_fields(const Scene& a, const Scene& b) {
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.vertex_normals, b.vertex_normals);
  EXPECT_EQ(a.texcoords, b.texcoords);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.face_normals, b.face_normals);
  EXPECT_EQ(a.face_materials, b.face_materials);
  EXPECT_EQ(a.face_smooth, b.face_smooth);
  ASSERT_EQ(a.materials.size(), b.materials.size());
  for (size_t i = 0; i < a.materials.size(); ++i) {
    const Material &x = a.materials[i], &y = b.materials[i];
    EXPECT_EQ(x.diffuse, y.diffuse);
    EXPECT_EQ(x.specular, y.specular);
    EXPECT_EQ(x.exponent, y.exponent);
    EXPECT_EQ(x.reflection, y.reflection);
    EXPECT_EQ(x.refraction, y.refraction);
    EXPECT_EQ(x.ior, y.ior);
    EXPECT_EQ(x.texture, y.texture);
  }
  ASSERT_EQ(a.lights.size(), b.lights.size());
  for (size_t i = 0; i < a.lights.size(); ++i) {
    EXPECT_EQ(a.lights[i].position, b.lights[i].position);
    EXPECT_EQ(a.lights[i].intensity, b.lights[i].intensity);
  }
  ASSERT_EQ(a.area_lights.size(), b.area_lights.size());
  for (size_t i = 0; i < a.area_lights.size(); ++i) {
    EXPECT_EQ(a.area_lights[i].power, b.area_lights[i].power);
    EXPECT_EQ(a.area_lights[i].faces, b.area_lights[i].faces);
  }
  ASSERT_EQ(a.textures.size(), b.textures.size());
  for (size_t i = 0; i < a.textures.size(); ++i) {
    EXPECT_EQ(a.textures[i].width, b.textures[i].width);
    EXPECT_EQ(a.textures[i].height, b.textures[i].height);
    EXPECT_EQ(a.textures[i].rgb, b.textures[i].rgb);
    EXPECT_EQ(a.textures[i].srgb8, b.textures[i].srgb8);
  }
}

TEST(SceneCodec, FullSceneRoundTrips) {
  const std::vector<Message> messages = encode_scene(full_scene()).messages;
  EXPECT_EQ(
      codes(messages),
      (std::vector<Code>{Code::kVertices, Code::kVertexNormals, Code::kFaces, Code::kFaceNormals,
                         Code::kFaceMaterials, Code::kMaterials, Code::kLights, Code::kAreaLights,
                         Code::kTexCoords, Code::kTexture, Code::kTexture, Code::kFaceSmooth}));
  EXPECT_EQ(messages[5].args.back(), std::to_string(2 * 44));  // the raw size
  EXPECT_EQ(messages[7].args.back(), std::to_string((8 + 4) + (8 + 8)));
  // The 8-bit map travels as its 3 bytes a texel; payloads that packing would
  // not shrink by an eighth go raw.
  EXPECT_EQ(messages[9].args, (std::vector<std::string>{"0", "2", "1", "f32", "raw", "24"}));
  EXPECT_EQ(messages[10].args, (std::vector<std::string>{"1", "1", "2", "srgb8", "raw", "6"}));
  const Scene decoded = send(messages);
  expect_same_shipped_fields(decoded, full_scene());
  // Names, objects and cameras stay on the server.
  EXPECT_EQ(decoded.materials[1].name, "");
  EXPECT_EQ(decoded.materials[1].texture_file, "");
  EXPECT_EQ(decoded.textures[1].file, "");
  EXPECT_TRUE(decoded.objects.empty());
  EXPECT_TRUE(decoded.cameras.empty());
  EXPECT_EQ(decoded.active_camera, -1);
}

TEST(SceneCodec, UnusedFeaturesAreNotSent) {
  const std::vector<Message> messages = encode_scene(minimal_scene()).messages;
  EXPECT_EQ(codes(messages), (std::vector<Code>{Code::kVertices, Code::kFaces, Code::kFaceNormals,
                                                Code::kFaceMaterials, Code::kMaterials}));
  const Scene decoded = send(messages);
  expect_same_shipped_fields(decoded, minimal_scene());
  EXPECT_TRUE(decoded.vertex_normals.empty());
  EXPECT_TRUE(decoded.texcoords.empty());
  EXPECT_TRUE(decoded.face_smooth.empty());
  EXPECT_TRUE(decoded.lights.empty());
  EXPECT_TRUE(decoded.area_lights.empty());
  EXPECT_TRUE(decoded.textures.empty());
}

TEST(SceneCodec, MessagesMayComeInAnyOrder) {
  std::vector<Message> messages = encode_scene(full_scene()).messages;
  std::reverse(messages.begin(), messages.end());  // textures 1 then 0, faces before vertices
  expect_same_shipped_fields(send(messages), full_scene());
}

TEST(SceneCodec, EmptySceneIsValid) {
  const Scene decoded = send(encode_scene(Scene{}).messages);
  EXPECT_TRUE(decoded.vertices.empty());
  EXPECT_TRUE(decoded.faces.empty());
}

TEST(SceneCodec, DecoderStartsOverAfterFinish) {
  SceneDecoder decoder;
  for (const Message& m : encode_scene(minimal_scene()).messages) decoder.accept(m);
  decoder.finish();
  for (const Message& m : encode_scene(full_scene()).messages)
    decoder.accept(m);  // no "sent twice"
  const DecodedScene decoded = decoder.finish();
  expect_same_shipped_fields(decoded.scene, full_scene());
  EXPECT_EQ(decoded.id, encode_scene(full_scene()).id) << "the id is of this scene alone";
}

TEST(SceneCodec, RefusesTexturesOfTheWrongSize) {
  Scene s = full_scene();
  s.textures[0].rgb.pop_back();
  EXPECT_THROW(encode_scene(s), std::invalid_argument);
  s = full_scene();
  s.textures[1].rgb = {1, 1, 1, 1, 1, 1};  // both forms at once
  EXPECT_THROW(encode_scene(s), std::invalid_argument);
}

// ---- Errors: each must name the message and the problem ----

void expect_decode_error(const std::function<void()>& action, Code reply, std::string_view needle) {
  try {
    action();
    ADD_FAILURE() << "no ProtocolError, expected \"" << needle << "\"";
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.reply(), reply) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "\"" << e.what() << "\" does not mention \"" << needle << "\"";
  }
}

void expect_scene_error(const Scene& scene, Code reply, std::string_view needle,
                        DecodeLimits limits = {}) {
  expect_decode_error([&] { send(encode_scene(scene).messages, limits); }, reply, needle);
}

// Embree aborts on a ray from beyond +-1.8e18: a client must never get such a scene.
TEST(SceneCodec, RefusesPointsBeyondTheRayRange) {
  Scene s = full_scene();
  s.vertices[1].z = 2e18f;
  expect_scene_error(s, Code::kBadPayload, "VERTICES: vertex 1 lies beyond +-1e18");
  s = full_scene();
  s.lights[0].position.x = -1.5e18f;
  expect_scene_error(s, Code::kBadPayload, "LIGHTS: light 0 lies beyond +-1e18");
  s = full_scene();
  s.vertices[1].z = 1e18f;  // the bound itself is in range
  EXPECT_NO_THROW(send(encode_scene(s).messages, {}));
}

// The full scene's messages, unpacked, with message `code` edited by `edit`
// (the line's raw size follows the edited payload).
void expect_edited_error(Code code, const std::function<void(Message&)>& edit, Code reply,
                         std::string_view needle) {
  std::vector<Message> messages = unpacked(encode_scene(full_scene()).messages);
  bool found = false;
  for (Message& m : messages)
    if (m.code == code && !found) {
      const size_t declared = std::stoull(m.args.back());
      ASSERT_EQ(declared, m.payload.size());
      edit(m);
      if (std::stoull(m.args.back()) == declared) m.args.back() = std::to_string(m.payload.size());
      found = true;
    }
  ASSERT_TRUE(found);
  expect_decode_error([&] { send(messages); }, reply, needle);
}

void put_f32(Message& m, size_t offset, float v) {
  std::memcpy(&m.payload[offset], &v, 4);
}

TEST(SceneCodecErrors, PayloadNotAMultipleOfTheRecordSize) {
  const auto add_byte = [](Message& m) { m.payload += 'x'; };
  expect_edited_error(Code::kVertices, add_byte, Code::kBadPayload,
                      "VERTICES: payload length 49 is not a multiple of 12 bytes (one vertex)");
  expect_edited_error(Code::kMaterials, add_byte, Code::kBadPayload,
                      "MATERIALS: payload length 89");
  expect_edited_error(Code::kLights, add_byte, Code::kBadPayload, "LIGHTS: payload length 25");
  expect_edited_error(Code::kTexCoords, add_byte, Code::kBadPayload, "multiple of 8 bytes");
  expect_edited_error(Code::kFaceMaterials, add_byte, Code::kBadPayload,
                      "FACEMATERIALS: payload length 9");
  expect_edited_error(Code::kTexture, add_byte, Code::kBadPayload,
                      "TEXTURE 0: payload length 25, expected 24");
  expect_edited_error(Code::kAreaLights, add_byte, Code::kBadPayload,
                      "AREALIGHTS: light 2: record truncated");
}

TEST(SceneCodecErrors, CountsBeyondLimits) {
  // Raw payloads are counted in records (a packed one's declared size is
  // checked before unpacking: SceneCodecPacking.PackedPayloadsAreBounded).
  const std::vector<Message> raw = unpacked(encode_scene(full_scene()).messages);
  const auto expect_scene_error = [&](const Scene&, Code reply, std::string_view needle,
                                      DecodeLimits limits) {
    expect_decode_error([&] { send(raw, limits); }, reply, needle);
  };
  const Scene s = full_scene();
  expect_scene_error(s, Code::kLimit, "VERTICES: 4 vertex records exceed the limit of 3",
                     {.max_vertices = 3});
  expect_scene_error(s, Code::kLimit, "the limit of 1", {.max_faces = 1});
  expect_scene_error(s, Code::kLimit, "MATERIALS: 2 material records exceed", {.max_materials = 1});
  expect_scene_error(s, Code::kLimit, "LIGHTS: 1 light records exceed", {.max_lights = 0});
  expect_scene_error(s, Code::kLimit, "AREALIGHTS: more than the limit of 1",
                     {.max_area_lights = 1});
  expect_scene_error(s, Code::kLimit, "TEXTURE 1: index exceeds the limit of 1",
                     {.max_textures = 1});
  expect_scene_error(s, Code::kLimit, "TEXTURE 0: 2x1 exceeds the limit of 1",
                     {.max_texture_side = 1});
  expect_scene_error(s, Code::kLimit, "texels exceed", {.max_texture_texels = 1});
  expect_scene_error(s, Code::kLimit, "TEXTURE 1: 2 texels exceed", {.max_total_texels = 3});
}

TEST(SceneCodecErrors, DuplicateMessages) {
  std::vector<Message> messages = encode_scene(full_scene()).messages;
  messages.push_back(messages[2]);
  expect_decode_error([&] { send(messages); }, Code::kBadSequence, "FACES: sent twice");
  messages = encode_scene(full_scene()).messages;
  messages.push_back(messages[9]);
  expect_decode_error([&] { send(messages); }, Code::kBadSequence, "TEXTURE 0: sent twice");
}

TEST(SceneCodecErrors, IndicesOutOfRange) {
  Scene s = full_scene();
  s.faces[1][2] = 4;
  expect_scene_error(s, Code::kBadPayload, "FACES: face 1 vertex index 4 >= vertex count 4");
  s = full_scene();
  s.face_materials[1] = 2;
  expect_scene_error(s, Code::kBadPayload, "FACEMATERIALS: face 1: index 2 >= material count 2");
  s = full_scene();
  s.area_lights[1].faces[1] = 7;
  expect_scene_error(s, Code::kBadPayload, "AREALIGHTS: light 1 face 1: index 7 >= face count 2");
  s = full_scene();
  s.materials[0].texture = 2;
  expect_scene_error(s, Code::kBadPayload,
                     "MATERIALS: material 0 texture index 2 >= texture count 2");
  s = full_scene();
  s.materials[0].texture = -2;
  expect_scene_error(s, Code::kBadPayload, "material 0 texture -2 is neither -1");
}

TEST(SceneCodecErrors, TextureIndicesMustBeContiguous) {
  std::vector<Message> messages = encode_scene(full_scene()).messages;
  messages.erase(messages.begin() + 9);  // TEXTURE 0
  expect_decode_error([&] { send(messages); }, Code::kBadPayload, "TEXTURE: index 0 missing");
}

// An edit that replaces argument `index` of a message.
std::function<void(Message&)> set_arg(size_t index, std::string value) {
  return [index, value](Message& m) { m.args.at(index) = value; };
}

TEST(SceneCodecErrors, TextureArguments) {
  expect_edited_error(Code::kTexture, set_arg(1, "0"), Code::kBadLine, "W and H must be");
  expect_edited_error(Code::kTexture, set_arg(0, "x"), Code::kBadLine,
                      "TEXTURE index: \"x\" is not an unsigned");
  expect_edited_error(Code::kTexture, set_arg(2, "2"), Code::kBadPayload,
                      "payload length 24, expected 48 for 2x2 RGB f32");
  expect_edited_error(Code::kTexture, set_arg(3, "srgb8"), Code::kBadPayload,
                      "payload length 24, expected 6 for 2x1 RGB srgb8");
  expect_edited_error(Code::kTexture, set_arg(3, "rgb8"), Code::kBadLine,
                      "TEXTURE 0 format: \"rgb8\" is neither srgb8 nor f32");
}

TEST(SceneCodecErrors, CountsThatMustMatch) {
  Scene s = full_scene();
  s.vertex_normals.pop_back();
  expect_scene_error(s, Code::kBadPayload, "VERTEXNORMALS: 3 records, but VERTICES has 4");
  s = full_scene();
  s.texcoords.push_back({0, 0});
  expect_scene_error(s, Code::kBadPayload, "TEXCOORDS: 5 records, but VERTICES has 4");
  s = full_scene();
  s.face_smooth.push_back(0);
  expect_scene_error(s, Code::kBadPayload, "FACESMOOTH: 3 records, but FACES has 2");
  s = full_scene();
  s.face_normals.pop_back();
  expect_scene_error(s, Code::kBadPayload, "FACENORMALS: 1 records, but FACES has 2");
  s = full_scene();
  s.face_materials.pop_back();
  expect_scene_error(s, Code::kBadPayload, "FACEMATERIALS: 1 records, but FACES has 2");
}

TEST(SceneCodecErrors, BadValues) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  expect_edited_error(
      Code::kVertices, [&](Message& m) { put_f32(m, 12 * 2 + 4, nan); }, Code::kBadPayload,
      "VERTICES: vertex 2 is not finite (nan)");
  expect_edited_error(
      Code::kFaceNormals, [&](Message& m) { put_f32(m, 0, inf); }, Code::kBadPayload,
      "FACENORMALS: face normal 0 is not finite (inf)");
  expect_edited_error(
      Code::kTexCoords, [&](Message& m) { put_f32(m, 8, -inf); }, Code::kBadPayload,
      "TEXCOORDS: texcoord 1 is not finite");
  expect_edited_error(
      Code::kLights, [&](Message& m) { put_f32(m, 16, -1); }, Code::kBadPayload,
      "LIGHTS: light 0 intensity is negative (-1)");
  expect_edited_error(
      Code::kAreaLights, [&](Message& m) { put_f32(m, 0, nan); }, Code::kBadPayload,
      "AREALIGHTS: light 0 power is not finite");
  expect_edited_error(
      Code::kTexture, [&](Message& m) { put_f32(m, 20, -0.5f); }, Code::kBadPayload,
      "TEXTURE 0: texel 1 value -0.5 is not finite and >= 0");
  expect_edited_error(
      Code::kFaceSmooth, [&](Message& m) { m.payload[1] = 2; }, Code::kBadPayload,
      "FACESMOOTH: face 1 flag 2 is neither 0 (flat) nor 1 (smooth)");
}

TEST(SceneCodecErrors, BadMaterials) {
  Scene s = full_scene();
  s.materials[1].diffuse.g = -0.1f;
  expect_scene_error(s, Code::kBadPayload, "MATERIALS: material 1 kd is negative");
  s = full_scene();
  s.materials[0].specular.b = std::numeric_limits<float>::infinity();
  expect_scene_error(s, Code::kBadPayload, "MATERIALS: material 0 ks is not finite");
  s = full_scene();
  s.materials[0].reflection = 0.75f;  // + 0.3 refraction
  expect_scene_error(s, Code::kBadPayload, "material 0: reflection + refraction = 1.05 exceeds 1");
  s = full_scene();
  s.materials[0].refraction = 1.5f;
  expect_scene_error(s, Code::kBadPayload, "material 0 refraction 1.5 exceeds 1");
  s = full_scene();
  s.materials[1].ior = 0;
  expect_scene_error(s, Code::kBadPayload, "material 1 ior 0 is not > 0");
  s = full_scene();
  s.materials[1].exponent = -1;
  expect_scene_error(s, Code::kBadPayload, "material 1 exponent is negative");
}

TEST(SceneCodecErrors, AreaLightFaceCountBeyondPayload) {
  expect_edited_error(
      Code::kAreaLights, [](Message& m) { m.payload[4] = 100; }, Code::kBadPayload,
      "AREALIGHTS: light 0 face count 100 needs 400 bytes, only 20 left");
}

TEST(SceneCodecErrors, FeaturesWithoutTheirData) {
  Scene s = full_scene();
  s.vertex_normals.clear();
  expect_scene_error(s, Code::kBadPayload,
                     "FACESMOOTH: face 1 is smooth but no VERTEXNORMALS were sent");
  s = full_scene();
  s.texcoords.clear();
  expect_scene_error(s, Code::kBadPayload, "MATERIALS: material 1 has texture 1 but no TEXCOORDS");
}

TEST(SceneCodecErrors, MissingRequiredArrays) {
  for (Code required : {Code::kVertices, Code::kFaces, Code::kFaceNormals, Code::kFaceMaterials,
                        Code::kMaterials}) {
    std::vector<Message> messages = encode_scene(minimal_scene()).messages;
    std::erase_if(messages, [&](const Message& m) { return m.code == required; });
    expect_decode_error(
        [&] { send(messages); }, Code::kBadSequence,
        "INIT: scene incomplete, " + std::string(protocol::word(required)) + " was not sent");
  }
}

TEST(SceneCodecErrors, NonSceneMessages) {
  SceneDecoder decoder;
  expect_decode_error([&] { decoder.accept(protocol::make_done(1)); }, Code::kBadSequence,
                      "expected a scene message (200..209, 211), got 401 DONE");
  expect_decode_error([&] { decoder.accept(protocol::make_ok()); }, Code::kBadSequence, "got OK");
  EXPECT_THROW(decoder.accept(protocol::make_error(Code::kError, "bye")), protocol::PeerError);
  EXPECT_TRUE(is_scene_message(Code::kFaceSmooth));
  EXPECT_FALSE(is_scene_message(Code::kInit));
}

// How many of `trials` random corruptions (1-3 bytes) of `good` are refused;
// every one must end in a ProtocolError or a valid scene, never in a crash
// or another exception type.
int flips_rejected(const std::string& good, int trials) {
  std::mt19937 rng(7);
  int rejected = 0;
  for (int trial = 0; trial < trials; ++trial) {
    std::string bytes = good;
    for (int flips = 1 + trial % 3; flips > 0; --flips)
      bytes[rng() % bytes.size()] = static_cast<char>(rng());
    try {
      protocol::MessageParser parser;
      parser.feed(bytes);
      SceneDecoder decoder;
      while (std::optional<Message> m = parser.next()) decoder.accept(*m);
      decoder.finish();
    } catch (const ProtocolError&) {
      ++rejected;
    }
  }
  return rejected;
}

// Random byte flips in a valid session, of raw and of packed payloads.
TEST(SceneCodecErrors, CorruptedStreamsFailCleanly) {
  for (const Scene& scene : {full_scene(), grid_scene(24)}) {
    const std::string good = wire(encode_scene(scene).messages);
    EXPECT_GT(flips_rejected(good, 1000), 500);  // most flips hit a checked byte
  }
}

// ---- Packing, ids, recordings ----

// The message of `code` in `messages`.
Message& find(std::vector<Message>& messages, Code code) {
  for (Message& m : messages)
    if (m.code == code) return m;
  throw std::logic_error("no such message");
}

TEST(SceneCodecPacking, LargePayloadsArePackedAndRoundTrip) {
  const Scene scene = grid_scene(64);
  EncodedScene encoded = encode_scene(scene);
  const Message& vertices = find(encoded.messages, Code::kVertices);
  EXPECT_EQ(vertices.args[0], "zstd");
  EXPECT_EQ(vertices.args[1], std::to_string(64 * 64 * 12));
  EXPECT_LT(vertices.payload.size(), 64u * 64 * 12 / 2);
  EXPECT_EQ(find(encoded.messages, Code::kFaceMaterials).args[0], "zstd");
  EXPECT_EQ(find(encoded.messages, Code::kTexture).args[3], "srgb8");
  const DecodedScene decoded = send_decoded(encoded.messages);
  expect_same_shipped_fields(decoded.scene, scene);
  EXPECT_EQ(decoded.id, encoded.id);
  EXPECT_EQ(encode_scene(scene).id, encoded.id) << "the same scene, the same id";
}

// The id is of the messages unpacked: packing (its level, the library's
// version) does not change it, and every byte of the scene does.
TEST(SceneCodecPacking, TheIdIsOfTheUnpackedMessages) {
  const Scene scene = grid_scene(32);
  const EncodedScene encoded = encode_scene(scene);
  const std::vector<Message> raw = unpacked(encoded.messages);
  EXPECT_NE(wire(raw), wire(encoded.messages));
  EXPECT_EQ(send_decoded(raw).id, encoded.id);
  Scene other = scene;
  other.textures[0].srgb8[100] ^= 1;
  EXPECT_NE(encode_scene(other).id, encoded.id);
  other = scene;
  other.vertices[5].x = std::nextafter(other.vertices[5].x, 1e9f);
  EXPECT_NE(encode_scene(other).id, encoded.id);
  EXPECT_TRUE(is_sha256_hex(encoded.id));
}

// A packed payload's declared raw size is checked against the decode limits
// before anything is allocated; a lying size or a corrupt stream is a 502.
TEST(SceneCodecPacking, PackedPayloadsAreBounded) {
  std::vector<Message> messages = encode_scene(grid_scene(64)).messages;
  auto edited = [&](Code code, const std::function<void(Message&)>& edit) {
    std::vector<Message> copy = messages;
    edit(find(copy, code));
    return copy;
  };
  expect_decode_error(
      [&] { send(edited(Code::kVertices, [](Message& m) { m.args[1] = "1000000000000"; })); },
      Code::kLimit, "VERTICES: raw size 1000000000000 bytes exceeds the limit of 201326592");
  expect_decode_error([&] { send(messages, {.max_vertices = 4095}); }, Code::kLimit,
                      "VERTICES: raw size 49152 bytes exceeds the limit of 49140");
  expect_decode_error(
      [&] { send(edited(Code::kVertices, [](Message& m) { m.args[1] = "49140"; })); },
      Code::kBadPayload, "VERTICES: zstd payload unpacks to more than the declared 49140 bytes");
  expect_decode_error(
      [&] { send(edited(Code::kVertices, [](Message& m) { m.args[1] = "49164"; })); },
      Code::kBadPayload, "VERTICES: zstd payload unpacks to 49152 bytes, not the declared 49164");
  expect_decode_error(
      [&] {
        send(edited(Code::kFaces, [](Message& m) { m.payload.resize(m.payload.size() / 2); }));
      },
      Code::kBadPayload, "FACES: zstd payload is corrupt");
  expect_decode_error(
      [&] { send(edited(Code::kTexture, [](Message& m) { m.args[5] = "12289"; })); },
      Code::kBadPayload, "TEXTURE 0: payload length 12289, expected 12288 for 64x64 RGB srgb8");
  messages = unpacked(messages);
  expect_decode_error([&] { send(edited(Code::kMaterials, [](Message& m) { m.args[1] = "43"; })); },
                      Code::kBadPayload,
                      "MATERIALS: raw payload of 44 bytes, but the line declares 43");
  expect_decode_error(
      [&] { send(edited(Code::kMaterials, [](Message& m) { m.args[0] = "lz4"; })); },
      Code::kBadLine, "MATERIALS packing: \"lz4\" is neither raw nor zstd");
  expect_decode_error([&] { send(edited(Code::kMaterials, [](Message& m) { m.args[1] = "-1"; })); },
                      Code::kBadLine, "MATERIALS raw: \"-1\" is not an unsigned 64-bit byte count");
  // A zstd bomb declared as small as the records it claims costs only that.
  Message bomb{Code::kFaceMaterials,
               {"zstd", "1024"},
               *protocol::zstd_pack(std::string(size_t{32} << 20, '\0'))};
  expect_decode_error([&] { SceneDecoder().accept(bomb); }, Code::kBadPayload,
                      "FACEMATERIALS: zstd payload unpacks to more than the declared");
}

TEST(SceneCodecPacking, RecordingsDecodeAsTheWireDoes) {
  const EncodedScene encoded = encode_scene(grid_scene(16));
  const std::string bytes = wire(encoded.messages);
  const DecodedScene decoded = decode_scene_recording(bytes);
  EXPECT_EQ(decoded.id, encoded.id);
  expect_same_shipped_fields(decoded.scene, grid_scene(16));
  expect_decode_error([&] { decode_scene_recording(bytes.substr(0, bytes.size() - 5)); },
                      Code::kBadPayload, "scene recording: it ends inside a message");
  expect_decode_error(
      [&] { decode_scene_recording(bytes + protocol::format(protocol::make_done(0))); },
      Code::kBadSequence, "got 401 DONE");
  expect_decode_error([&] { decode_scene_recording(""); }, Code::kBadSequence, "scene incomplete");
}

// ---- The example session of docs/protocol.md ----

// "C:"/"S:" lines with payload sizes; every line really parses.
std::string transcript(const std::vector<std::pair<char, protocol::Message>>& session) {
  std::string text;
  protocol::MessageParser parser;
  for (const auto& [from, m] : session) {
    parser.feed(protocol::format(m));
    EXPECT_EQ(parser.next(), m);
    std::string line = std::string(1, from) + ": " + protocol::format_header(m);
    line.pop_back();  // "\n"
    if (!m.payload.empty()) line += "  + " + std::to_string(m.payload.size()) + " payload bytes";
    text += line + "\n";
  }
  return text;
}

Scene example_scene() {
  Scene scene = minimal_scene();
  scene.materials[0].diffuse = {0.8f, 0.8f, 0.8f};
  scene.lights = {PointLight{"lamp", {0, 0, 2}, {5, 5, 5}}};
  return scene;
}

protocol::RenderJob example_job() {
  protocol::RenderJob job;
  job.frame = 0;
  job.params.width = 5;
  job.params.height = 2;
  job.params.block_width = 2;
  job.params.block_height = 2;
  job.params.algorithm = Algorithm::kPathTracing;
  job.params.spp = 16;
  job.params.seed = 42;
  job.params.camera = CameraView{{0.5f, -3, 1}, {0.5f, 0.5f, 0}, {0, 0, 1}, 40};
  return job;
}

// A whole session for a one-triangle scene; docs/protocol.md must contain
// exactly this text.
std::string example_session() {
  using namespace protocol;
  std::vector<std::pair<char, Message>> session = {{'C', make_hello("s3cret")}, {'S', make_ok()}};
  EncodedScene encoded = encode_scene(example_scene());
  session.emplace_back('S', make_scene(encoded.id));
  session.emplace_back('C', make_ok());
  for (Message& m : encoded.messages) {
    session.emplace_back('S', std::move(m));
    session.emplace_back('C', make_ok());
  }
  const RenderJob job = example_job();
  session.emplace_back('S', make_init(job.params));
  session.emplace_back('C', make_ok());
  session.emplace_back('S', make_render(job));
  const BlockGrid grid = block_grid(job.params);
  const std::vector<uint32_t> blocks = {0, 2};  // the other client has block 1
  session.emplace_back('S', make_assign({0, blocks}));
  for (uint32_t b : blocks) {
    const uint32_t pixels = grid.block(b).pixel_count();
    session.emplace_back('C', make_block(BlockResult{0, b, std::vector<float>(3 * pixels, 0.5f),
                                                     std::vector<uint32_t>(pixels, 16),
                                                     std::vector<float>(pixels, 0.01f)}));
  }
  session.emplace_back('C', make_done(0));
  session.emplace_back('S', make_quit());
  return transcript(session);
}

// The same client reconnecting (or any client that holds the scene): only
// the id travels.
std::string example_reconnect() {
  using namespace protocol;
  const std::string id = encode_scene(example_scene()).id;
  return transcript({{'C', make_hello("s3cret")},
                     {'S', make_ok()},
                     {'S', make_scene(id)},
                     {'C', make_have(id)},
                     {'S', make_init(example_job().params)},
                     {'C', make_ok()}});
}

TEST(SceneCodecDocs, ExampleSessionInDocsIsCurrent) {
  std::ifstream file(std::string(DTRACER_SOURCE_DIR) + "/docs/protocol.md");
  ASSERT_TRUE(file) << "docs/protocol.md missing";
  std::stringstream docs;
  docs << file.rdbuf();
  for (const std::string& session : {example_session(), example_reconnect()})
    EXPECT_NE(docs.str().find(session), std::string::npos) << "paste into docs/protocol.md:\n"
                                                           << session;
}

}  // namespace
}  // namespace dtracer
