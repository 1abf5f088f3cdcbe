#include "core/protocol/scene_codec.h"

#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/protocol/payload_packing.h"
#include "core/scene/scene_validate.h"

namespace dtracer {
namespace {

using protocol::Code;
using protocol::Message;
using protocol::Packing;
using protocol::PayloadReader;
using protocol::PayloadWriter;
using protocol::ProtocolError;

// Record sizes in bytes (docs/protocol.md).
constexpr size_t kVec3Bytes = 12;
constexpr size_t kVec2Bytes = 8;
constexpr size_t kMaterialBytes = 44;
constexpr size_t kLightBytes = 24;
constexpr size_t kAreaLightHeaderBytes = 8;

// How TEXTURE's texels are written: an 8-bit map's bytes (sRGB-encoded, as
// in the file), or linear floats for a map of more bits.
enum class TexelFormat : uint8_t { kSrgb8, kF32 };
constexpr std::string_view texel_format_word(TexelFormat f) {
  return f == TexelFormat::kSrgb8 ? "srgb8" : "f32";
}
constexpr size_t texel_bytes(TexelFormat f) {
  return f == TexelFormat::kSrgb8 ? 3 : 12;
}

// Tolerates the rounding of r + t = 1 written as two decimal fractions.
constexpr float kFractionSlack = 1e-6f;

std::string name(Code code) {
  return std::string(protocol::word(code));
}

std::string number(float v) {
  std::array<char, 32> buffer;
  const auto [end, error] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
  return std::string(buffer.data(), end);
}

[[noreturn]] void bad_payload(std::string text) {
  throw ProtocolError(Code::kBadPayload, std::move(text));
}
[[noreturn]] void over_limit(std::string text) {
  throw ProtocolError(Code::kLimit, std::move(text));
}

// ---- Encoding ----

// A scene message before packing: its own arguments and its raw payload.
struct RawMessage {
  Code code;
  std::vector<std::string> args;  // without <packing> <raw>
  std::string payload;
};

RawMessage payload_message(Code code, std::string payload) {
  return RawMessage{code, {}, std::move(payload)};
}

template <typename Vec>
RawMessage encode_floats(Code code, const std::vector<Vec>& values) {
  PayloadWriter writer(values.size() * sizeof(Vec));
  for (const Vec& v : values)
    for (int i = 0; i < Vec::length(); ++i) writer.f32(v[i]);
  return payload_message(code, writer.take());
}

RawMessage encode_faces(const std::vector<glm::uvec3>& faces) {
  PayloadWriter writer(faces.size() * kVec3Bytes);
  for (const glm::uvec3& f : faces)
    for (int i = 0; i < 3; ++i) writer.u32(f[i]);
  return payload_message(Code::kFaces, writer.take());
}

RawMessage encode_u32s(Code code, const std::vector<uint32_t>& values) {
  PayloadWriter writer(values.size() * 4);
  writer.u32s(values);
  return payload_message(code, writer.take());
}

RawMessage encode_face_smooth(const std::vector<uint8_t>& smooth) {
  PayloadWriter writer(smooth.size());
  for (uint8_t s : smooth) writer.u8(s);
  return payload_message(Code::kFaceSmooth, writer.take());
}

void write_vec3(PayloadWriter& writer, const glm::vec3& v) {
  for (int i = 0; i < 3; ++i) writer.f32(v[i]);
}

RawMessage encode_materials(const std::vector<Material>& materials) {
  PayloadWriter writer(materials.size() * kMaterialBytes);
  for (const Material& m : materials) {
    write_vec3(writer, m.diffuse);
    write_vec3(writer, m.specular);
    writer.f32(m.exponent);
    writer.f32(m.reflection);
    writer.f32(m.refraction);
    writer.f32(m.ior);
    writer.i32(m.texture);
  }
  return payload_message(Code::kMaterials, writer.take());
}

RawMessage encode_lights(const std::vector<PointLight>& lights) {
  PayloadWriter writer(lights.size() * kLightBytes);
  for (const PointLight& light : lights) {
    write_vec3(writer, light.position);
    write_vec3(writer, light.intensity);
  }
  return payload_message(Code::kLights, writer.take());
}

RawMessage encode_area_lights(const std::vector<AreaLight>& lights) {
  PayloadWriter writer;
  for (const AreaLight& light : lights) {
    if (light.faces.size() > std::numeric_limits<uint32_t>::max())
      throw std::invalid_argument("encode_scene: area light " + light.name + " has too many faces");
    writer.f32(light.power);
    writer.u32(static_cast<uint32_t>(light.faces.size()));
    for (uint32_t face : light.faces) writer.u32(face);
  }
  return payload_message(Code::kAreaLights, writer.take());
}

RawMessage encode_texture(uint32_t index, const Texture& texture) {
  const uint64_t values = uint64_t{texture.width} * texture.height * 3;
  const TexelFormat format = texture.is_8bit() ? TexelFormat::kSrgb8 : TexelFormat::kF32;
  const size_t held = texture.is_8bit() ? texture.srgb8.size() : texture.rgb.size();
  if (held != values || (texture.is_8bit() && !texture.rgb.empty()))
    throw std::invalid_argument("encode_scene: texture " + std::to_string(index) + " (" +
                                texture.file + ") holds " + std::to_string(held) + " " +
                                std::string(texel_format_word(format)) +
                                " values (and one array only), not W*H*3");
  std::string payload;
  if (format == TexelFormat::kSrgb8) {
    payload.assign(texture.srgb8.begin(), texture.srgb8.end());
  } else {
    PayloadWriter writer(texture.rgb.size() * 4);
    writer.f32s(texture.rgb);
    payload = writer.take();
  }
  return RawMessage{Code::kTexture,
                    {std::to_string(index), std::to_string(texture.width),
                     std::to_string(texture.height), std::string(texel_format_word(format))},
                    std::move(payload)};
}

// The <packing> <raw> arguments that end every scene message's line.
std::vector<std::string> with_packing(std::vector<std::string> args, Packing packing,
                                      size_t raw_size) {
  args.emplace_back(protocol::packing_word(packing));
  args.push_back(std::to_string(raw_size));
  return args;
}

// The id covers each message as it would be sent unpacked: its line (with
// `raw <size>`) and its raw payload.
void hash_unpacked(Sha256& hash, Code code, const std::vector<std::string>& args,
                   std::string_view payload) {
  hash.update(protocol::format_header(code, with_packing(args, Packing::kRaw, payload.size()),
                                      payload.size()));
  hash.update(payload);
}

Message packed(RawMessage raw) {
  const size_t raw_size = raw.payload.size();
  if (std::optional<std::string> zstd = protocol::zstd_pack(raw.payload))
    return Message{raw.code, with_packing(std::move(raw.args), Packing::kZstd, raw_size),
                   std::move(*zstd)};
  return Message{raw.code, with_packing(std::move(raw.args), Packing::kRaw, raw_size),
                 std::move(raw.payload)};
}

// ---- Decoding ----

// The number of fixed-size records in m's payload, checked against `limit`
// before the caller allocates for them.
size_t record_count(const Message& m, size_t record_bytes, uint64_t limit, const char* unit) {
  if (m.payload.size() % record_bytes != 0)
    bad_payload(name(m.code) + ": payload length " + std::to_string(m.payload.size()) +
                " is not a multiple of " + std::to_string(record_bytes) + " bytes (one " + unit +
                ")");
  const uint64_t count = m.payload.size() / record_bytes;
  if (count > limit)
    over_limit(name(m.code) + ": " + std::to_string(count) + " " + unit +
               " records exceed the limit of " + std::to_string(limit));
  return static_cast<size_t>(count);
}

// Names record `index` of message `code`, e.g. "MATERIALS: material 3 kd".
std::string field_name(Code code, const char* unit, size_t index, const char* field) {
  std::string text = name(code) + ": " + unit + " " + std::to_string(index);
  if (*field != '\0') text += std::string(" ") + field;
  return text;
}

float read_finite(PayloadReader& reader, Code code, const char* unit, size_t index,
                  const char* field) {
  const float v = reader.f32();
  if (!std::isfinite(v))
    bad_payload(field_name(code, unit, index, field) + " is not finite (" + number(v) + ")");
  return v;
}

float read_non_negative(PayloadReader& reader, Code code, const char* unit, size_t index,
                        const char* field) {
  const float v = read_finite(reader, code, unit, index, field);
  if (v < 0) bad_payload(field_name(code, unit, index, field) + " is negative (" + number(v) + ")");
  return v;
}

glm::vec3 read_finite_vec3(PayloadReader& reader, Code code, const char* unit, size_t index,
                           const char* field = "") {
  glm::vec3 v;
  for (int i = 0; i < 3; ++i) v[i] = read_finite(reader, code, unit, index, field);
  return v;
}

glm::vec3 read_colour(PayloadReader& reader, Code code, const char* unit, size_t index,
                      const char* field) {
  glm::vec3 v;
  for (int i = 0; i < 3; ++i) v[i] = read_non_negative(reader, code, unit, index, field);
  return v;
}

std::vector<glm::vec3> decode_vec3s(const Message& m, uint64_t limit, const char* unit) {
  std::vector<glm::vec3> values(record_count(m, kVec3Bytes, limit, unit));
  PayloadReader reader(m.payload, protocol::word(m.code));
  for (size_t i = 0; i < values.size(); ++i) values[i] = read_finite_vec3(reader, m.code, unit, i);
  return values;
}

float read_fraction(PayloadReader& reader, size_t index, const char* field) {
  const float v = read_non_negative(reader, Code::kMaterials, "material", index, field);
  if (v > 1)
    bad_payload(field_name(Code::kMaterials, "material", index, field) + " " + number(v) +
                " exceeds 1");
  return v;
}

Material read_material(PayloadReader& reader, size_t index) {
  Material m;
  m.diffuse = read_colour(reader, Code::kMaterials, "material", index, "kd");
  m.specular = read_colour(reader, Code::kMaterials, "material", index, "ks");
  m.exponent = read_non_negative(reader, Code::kMaterials, "material", index, "exponent");
  m.reflection = read_fraction(reader, index, "reflection");
  m.refraction = read_fraction(reader, index, "refraction");
  if (m.reflection + m.refraction > 1 + kFractionSlack)
    bad_payload(field_name(Code::kMaterials, "material", index, "") +
                ": reflection + refraction = " + number(m.reflection + m.refraction) +
                " exceeds 1");
  m.ior = read_finite(reader, Code::kMaterials, "material", index, "ior");
  if (!(m.ior > 0))
    bad_payload(field_name(Code::kMaterials, "material", index, "ior") + " " + number(m.ior) +
                " is not > 0");
  m.texture = reader.i32();
  if (m.texture < -1)
    bad_payload(field_name(Code::kMaterials, "material", index, "texture") + " " +
                std::to_string(m.texture) + " is neither -1 (none) nor a texture index");
  return m;
}

template <typename T>
T parse_arg(const std::string& token, const std::string& what, const char* kind) {
  T value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || token.empty() || end != token.data() + token.size())
    throw ProtocolError(Code::kBadLine, what + ": \"" + token + "\" is not " + kind);
  return value;
}

uint32_t parse_texture_arg(const std::string& token, const char* field) {
  return parse_arg<uint32_t>(token, std::string("TEXTURE ") + field, "an unsigned 32-bit integer");
}

// The end of a scene message's line: <packing> <raw>.
struct PackedForm {
  Packing packing = Packing::kRaw;
  uint64_t raw_size = 0;
  std::vector<std::string> args;  // the message's own arguments, before those two
};

PackedForm packed_form(const Message& m) {
  if (m.args.size() < 2)
    throw ProtocolError(Code::kBadLine, name(m.code) + ": expected <packing> <raw> before <LGT>");
  PackedForm form;
  const std::string& packing = m.args[m.args.size() - 2];
  const std::optional<Packing> known = protocol::packing_from_word(packing);
  if (!known)
    throw ProtocolError(Code::kBadLine,
                        name(m.code) + " packing: \"" + packing + "\" is neither raw nor zstd");
  form.packing = *known;
  form.raw_size =
      parse_arg<uint64_t>(m.args.back(), name(m.code) + " raw", "an unsigned 64-bit byte count");
  form.args.assign(m.args.begin(), m.args.end() - 2);
  return form;
}

// The most raw bytes a message of `code` may unpack to under `limits`
// (TEXTURE's exact size comes from its header).
uint64_t raw_size_limit(Code code, const DecodeLimits& limits) {
  switch (code) {
    case Code::kVertices:
    case Code::kVertexNormals:
      return uint64_t{limits.max_vertices} * kVec3Bytes;
    case Code::kTexCoords:
      return uint64_t{limits.max_vertices} * kVec2Bytes;
    case Code::kFaces:
    case Code::kFaceNormals:
      return uint64_t{limits.max_faces} * kVec3Bytes;
    case Code::kFaceMaterials:
      return uint64_t{limits.max_faces} * 4;
    case Code::kFaceSmooth:
      return limits.max_faces;
    case Code::kMaterials:
      return uint64_t{limits.max_materials} * kMaterialBytes;
    case Code::kLights:
      return uint64_t{limits.max_lights} * kLightBytes;
    case Code::kAreaLights:
      return uint64_t{limits.max_area_lights} * kAreaLightHeaderBytes +
             limits.max_area_light_faces * 4;
    default:
      return 0;
  }
}

// Every index in `indices` must be below `count`; names the first that is not.
template <typename Index>
void check_indices(const std::vector<Index>& indices, uint64_t count, const std::string& what,
                   const std::string& target) {
  for (size_t i = 0; i < indices.size(); ++i)
    if (indices[i] >= count)
      bad_payload(what + " " + std::to_string(i) + ": index " + std::to_string(indices[i]) +
                  " >= " + target + " count " + std::to_string(count));
}

void check_same_count(Code code, size_t count, Code reference_code, size_t reference_count) {
  if (count != reference_count)
    bad_payload(name(code) + ": " + std::to_string(count) + " records, but " +
                name(reference_code) + " has " + std::to_string(reference_count));
}

[[noreturn]] void reject_non_scene(const Message& m) {
  const std::string got = m.code == Code::kOk
                              ? "OK"
                              : std::to_string(static_cast<unsigned>(m.code)) + " " + name(m.code);
  if (protocol::is_error(m.code))
    throw protocol::PeerError(m.code,
                              "peer sent " + got + ": " + std::string(protocol::free_text(m)));
  throw ProtocolError(Code::kBadSequence, "expected a scene message (200..209, 211), got " + got);
}

}  // namespace

bool is_scene_message(Code code) {
  return (code >= Code::kVertices && code <= Code::kTexture) || code == Code::kFaceSmooth;
}

uint64_t EncodedScene::wire_bytes() const {
  uint64_t bytes = 0;
  for (const Message& m : messages) bytes += protocol::format_header(m).size() + m.payload.size();
  return bytes;
}

EncodedScene encode_scene(const Scene& scene) {
  std::vector<RawMessage> raw;
  raw.push_back(encode_floats(Code::kVertices, scene.vertices));
  if (!scene.vertex_normals.empty())
    raw.push_back(encode_floats(Code::kVertexNormals, scene.vertex_normals));
  raw.push_back(encode_faces(scene.faces));
  raw.push_back(encode_floats(Code::kFaceNormals, scene.face_normals));
  raw.push_back(encode_u32s(Code::kFaceMaterials, scene.face_materials));
  raw.push_back(encode_materials(scene.materials));
  if (!scene.lights.empty()) raw.push_back(encode_lights(scene.lights));
  if (!scene.area_lights.empty()) raw.push_back(encode_area_lights(scene.area_lights));
  if (!scene.texcoords.empty()) raw.push_back(encode_floats(Code::kTexCoords, scene.texcoords));
  for (size_t i = 0; i < scene.textures.size(); ++i)
    raw.push_back(encode_texture(static_cast<uint32_t>(i), scene.textures[i]));
  if (!scene.face_smooth.empty()) raw.push_back(encode_face_smooth(scene.face_smooth));
  EncodedScene encoded;
  Sha256 hash;
  for (RawMessage& m : raw) {
    hash_unpacked(hash, m.code, m.args, m.payload);
    encoded.messages.push_back(packed(std::move(m)));
  }
  encoded.id = hash.hex_digest();
  return encoded;
}

DecodedScene decode_scene_recording(std::string_view bytes, DecodeLimits limits) {
  protocol::MessageParser parser;
  SceneDecoder decoder(limits);
  parser.feed(bytes);
  while (std::optional<Message> m = parser.next()) decoder.accept(*m);
  if (parser.buffered() != 0)
    bad_payload("scene recording: it ends inside a message (" + std::to_string(parser.buffered()) +
                " bytes of it)");
  return decoder.finish();
}

SceneDecoder::SceneDecoder(DecodeLimits limits) : limits_(limits) {}

struct SceneDecoder::TextureHeader {
  std::string what;  // "TEXTURE <index>"
  uint32_t index = 0, width = 0, height = 0;
  TexelFormat format = TexelFormat::kSrgb8;
  uint64_t texels = 0;
};

void SceneDecoder::accept(const Message& m) {
  if (!is_scene_message(m.code)) reject_non_scene(m);
  if (m.code != Code::kTexture && !received_.insert(m.code).second)
    throw ProtocolError(Code::kBadSequence, name(m.code) + ": sent twice");
  const PackedForm form = packed_form(m);
  std::optional<TextureHeader> texture;
  // The raw size is bounded before anything is unpacked (and allocated); a
  // raw payload is counted in records below.
  if (m.code == Code::kTexture) {
    texture = check_texture_header(Message{m.code, form.args, {}});
    const uint64_t expected = texture->texels * texel_bytes(texture->format);
    if (form.raw_size != expected)
      bad_payload(texture->what + ": payload length " + std::to_string(form.raw_size) +
                  ", expected " + std::to_string(expected) + " for " + form.args[1] + "x" +
                  form.args[2] + " RGB " + form.args[3]);
  } else if (form.packing == Packing::kZstd && form.raw_size > raw_size_limit(m.code, limits_)) {
    over_limit(name(m.code) + ": raw size " + std::to_string(form.raw_size) +
               " bytes exceeds the limit of " + std::to_string(raw_size_limit(m.code, limits_)) +
               " (the decode limits)");
  }
  Message unpacked{m.code, {}, {}};
  if (form.packing == Packing::kZstd) {
    unpacked.payload = protocol::zstd_unpack(m.payload, form.raw_size, name(m.code));
  } else if (m.payload.size() != form.raw_size) {
    bad_payload(name(m.code) + ": raw payload of " + std::to_string(m.payload.size()) +
                " bytes, but the line declares " + std::to_string(form.raw_size));
  }
  const Message& body = form.packing == Packing::kZstd ? unpacked : m;
  hash_unpacked(hash_, m.code, form.args, body.payload);
  switch (m.code) {
    case Code::kVertices:
      return accept_vertices(body);
    case Code::kVertexNormals:
      return accept_vertex_normals(body);
    case Code::kFaces:
      return accept_faces(body);
    case Code::kFaceNormals:
      return accept_face_normals(body);
    case Code::kFaceMaterials:
      return accept_face_materials(body);
    case Code::kMaterials:
      return accept_materials(body);
    case Code::kLights:
      return accept_lights(body);
    case Code::kAreaLights:
      return accept_area_lights(body);
    case Code::kTexCoords:
      return accept_texcoords(body);
    case Code::kTexture:
      return accept_texture(*texture, body.payload);
    case Code::kFaceSmooth:
      return accept_face_smooth(body);
    default:
      return;  // not a scene message: rejected above
  }
}

void SceneDecoder::accept_vertices(const Message& m) {
  scene_.vertices = decode_vec3s(m, limits_.max_vertices, "vertex");
}

void SceneDecoder::accept_vertex_normals(const Message& m) {
  scene_.vertex_normals = decode_vec3s(m, limits_.max_vertices, "vertex normal");
}

void SceneDecoder::accept_faces(const Message& m) {
  scene_.faces.resize(record_count(m, kVec3Bytes, limits_.max_faces, "face"));
  PayloadReader reader(m.payload, "FACES");
  for (glm::uvec3& face : scene_.faces)
    for (int i = 0; i < 3; ++i) face[i] = reader.u32();
}

void SceneDecoder::accept_face_normals(const Message& m) {
  scene_.face_normals = decode_vec3s(m, limits_.max_faces, "face normal");
}

void SceneDecoder::accept_face_materials(const Message& m) {
  scene_.face_materials.resize(record_count(m, 4, limits_.max_faces, "face material"));
  PayloadReader reader(m.payload, "FACEMATERIALS");
  for (uint32_t& material : scene_.face_materials) material = reader.u32();
}

void SceneDecoder::accept_materials(const Message& m) {
  scene_.materials.resize(record_count(m, kMaterialBytes, limits_.max_materials, "material"));
  PayloadReader reader(m.payload, "MATERIALS");
  for (size_t i = 0; i < scene_.materials.size(); ++i)
    scene_.materials[i] = read_material(reader, i);
}

void SceneDecoder::accept_lights(const Message& m) {
  scene_.lights.resize(record_count(m, kLightBytes, limits_.max_lights, "light"));
  PayloadReader reader(m.payload, "LIGHTS");
  for (size_t i = 0; i < scene_.lights.size(); ++i) {
    scene_.lights[i].position = read_finite_vec3(reader, m.code, "light", i, "position");
    scene_.lights[i].intensity = read_colour(reader, m.code, "light", i, "intensity");
  }
}

void SceneDecoder::accept_area_lights(const Message& m) {
  PayloadReader reader(m.payload, "AREALIGHTS");
  while (reader.remaining() > 0) {
    const size_t index = scene_.area_lights.size();
    if (index == limits_.max_area_lights)
      over_limit("AREALIGHTS: more than the limit of " + std::to_string(limits_.max_area_lights) +
                 " lights");
    if (reader.remaining() < kAreaLightHeaderBytes)
      bad_payload(field_name(m.code, "light", index, "") + ": record truncated (" +
                  std::to_string(reader.remaining()) + " bytes left, 8 needed)");
    AreaLight light;
    light.power = read_non_negative(reader, m.code, "light", index, "power");
    const uint32_t count = reader.u32();
    // Checked against the bytes present before the faces are allocated.
    if (count > reader.remaining() / 4)
      bad_payload(field_name(m.code, "light", index, "face count") + " " + std::to_string(count) +
                  " needs " + std::to_string(uint64_t{count} * 4) + " bytes, only " +
                  std::to_string(reader.remaining()) + " left");
    area_light_faces_ += count;
    if (area_light_faces_ > limits_.max_area_light_faces)
      over_limit("AREALIGHTS: more than the limit of " +
                 std::to_string(limits_.max_area_light_faces) + " faces in all area lights");
    light.faces.resize(count);
    for (uint32_t& face : light.faces) face = reader.u32();
    scene_.area_lights.push_back(std::move(light));
  }
}

void SceneDecoder::accept_texcoords(const Message& m) {
  scene_.texcoords.resize(record_count(m, kVec2Bytes, limits_.max_vertices, "texcoord"));
  PayloadReader reader(m.payload, "TEXCOORDS");
  for (size_t i = 0; i < scene_.texcoords.size(); ++i)
    for (int axis = 0; axis < 2; ++axis)
      scene_.texcoords[i][axis] = read_finite(reader, m.code, "texcoord", i, "");
}

SceneDecoder::TextureHeader SceneDecoder::check_texture_header(const Message& m) const {
  if (m.args.size() != 4)
    throw ProtocolError(Code::kBadLine, "TEXTURE: expected <index> <W> <H> <srgb8|f32>");
  TextureHeader header;
  header.index = parse_texture_arg(m.args[0], "index");
  header.width = parse_texture_arg(m.args[1], "W");
  header.height = parse_texture_arg(m.args[2], "H");
  header.what = "TEXTURE " + m.args[0];
  const std::string& what = header.what;
  if (m.args[3] == texel_format_word(TexelFormat::kSrgb8)) {
    header.format = TexelFormat::kSrgb8;
  } else if (m.args[3] == texel_format_word(TexelFormat::kF32)) {
    header.format = TexelFormat::kF32;
  } else {
    throw ProtocolError(Code::kBadLine,
                        what + " format: \"" + m.args[3] + "\" is neither srgb8 nor f32");
  }
  if (header.index >= limits_.max_textures)
    over_limit(what + ": index exceeds the limit of " + std::to_string(limits_.max_textures) +
               " textures");
  if (textures_.count(header.index) != 0)
    throw ProtocolError(Code::kBadSequence, what + ": sent twice");
  if (header.width == 0 || header.height == 0)
    throw ProtocolError(Code::kBadLine, what + ": W and H must be at least 1");
  if (header.width > limits_.max_texture_side || header.height > limits_.max_texture_side)
    over_limit(what + ": " + m.args[1] + "x" + m.args[2] + " exceeds the limit of " +
               std::to_string(limits_.max_texture_side) + " per side");
  header.texels = uint64_t{header.width} * header.height;
  if (header.texels > limits_.max_texture_texels ||
      total_texels_ + header.texels > limits_.max_total_texels)
    over_limit(what + ": " + std::to_string(header.texels) + " texels exceed the limit of " +
               std::to_string(limits_.max_texture_texels) + " per texture or " +
               std::to_string(limits_.max_total_texels) + " in all");
  return header;
}

void SceneDecoder::accept_texture(const TextureHeader& header, const std::string& payload) {
  Texture texture;
  texture.width = header.width;
  texture.height = header.height;
  if (header.format == TexelFormat::kSrgb8) {
    texture.srgb8.assign(payload.begin(), payload.end());  // every byte is a valid code
  } else {
    texture.rgb.resize(header.texels * 3);
    PayloadReader reader(payload, header.what);
    for (size_t i = 0; i < texture.rgb.size(); ++i) {
      const float v = reader.f32();
      if (!(std::isfinite(v) && v >= 0))
        bad_payload(header.what + ": texel " + std::to_string(i / 3) + " value " + number(v) +
                    " is not finite and >= 0");
      texture.rgb[i] = v;
    }
  }
  total_texels_ += header.texels;
  textures_.emplace(header.index, std::move(texture));
}

void SceneDecoder::accept_face_smooth(const Message& m) {
  scene_.face_smooth.resize(record_count(m, 1, limits_.max_faces, "face"));
  PayloadReader reader(m.payload, "FACESMOOTH");
  for (size_t i = 0; i < scene_.face_smooth.size(); ++i) {
    scene_.face_smooth[i] = reader.u8();
    if (scene_.face_smooth[i] > 1)
      bad_payload("FACESMOOTH: face " + std::to_string(i) + " flag " +
                  std::to_string(scene_.face_smooth[i]) + " is neither 0 (flat) nor 1 (smooth)");
  }
}

DecodedScene SceneDecoder::finish() {
  for (Code required :
       {Code::kVertices, Code::kFaces, Code::kFaceNormals, Code::kFaceMaterials, Code::kMaterials})
    if (received_.count(required) == 0)
      throw ProtocolError(Code::kBadSequence,
                          "INIT: scene incomplete, " + name(required) + " was not sent");
  collect_textures();
  check_counts();
  check_references();
  DecodedScene decoded{std::move(scene_), hash_.hex_digest()};
  *this = SceneDecoder(limits_);
  return decoded;
}

// TEXTURE messages may come in any order but must number 0..k-1.
void SceneDecoder::collect_textures() {
  uint32_t expected = 0;
  for (auto& [index, texture] : textures_) {
    if (index != expected)
      bad_payload("TEXTURE: index " + std::to_string(expected) + " missing (" +
                  std::to_string(textures_.size()) + " textures sent, highest index " +
                  std::to_string(textures_.rbegin()->first) + ")");
    scene_.textures.push_back(std::move(texture));
    ++expected;
  }
  textures_.clear();
}

void SceneDecoder::check_counts() const {
  const Scene& s = scene_;
  if (received_.count(Code::kVertexNormals))
    check_same_count(Code::kVertexNormals, s.vertex_normals.size(), Code::kVertices,
                     s.vertices.size());
  if (received_.count(Code::kTexCoords))
    check_same_count(Code::kTexCoords, s.texcoords.size(), Code::kVertices, s.vertices.size());
  check_same_count(Code::kFaceNormals, s.face_normals.size(), Code::kFaces, s.faces.size());
  check_same_count(Code::kFaceMaterials, s.face_materials.size(), Code::kFaces, s.faces.size());
  if (received_.count(Code::kFaceSmooth))
    check_same_count(Code::kFaceSmooth, s.face_smooth.size(), Code::kFaces, s.faces.size());
}

void SceneDecoder::check_references() const {
  const Scene& s = scene_;
  for (size_t i = 0; i < s.vertices.size(); ++i)
    if (!within_coordinate_range(s.vertices[i]))
      bad_payload("VERTICES: vertex " + std::to_string(i) +
                  " lies beyond +-1e18, where rays cannot be traced");
  for (size_t i = 0; i < s.lights.size(); ++i)
    if (!within_coordinate_range(s.lights[i].position))
      bad_payload("LIGHTS: light " + std::to_string(i) +
                  " lies beyond +-1e18, where rays cannot be traced");
  for (size_t i = 0; i < s.faces.size(); ++i)
    for (int corner = 0; corner < 3; ++corner)
      if (s.faces[i][corner] >= s.vertices.size())
        bad_payload("FACES: face " + std::to_string(i) + " vertex index " +
                    std::to_string(s.faces[i][corner]) + " >= vertex count " +
                    std::to_string(s.vertices.size()));
  check_indices(s.face_materials, s.materials.size(), "FACEMATERIALS: face", "material");
  for (size_t i = 0; i < s.area_lights.size(); ++i) {
    check_indices(s.area_lights[i].faces, s.faces.size(),
                  "AREALIGHTS: light " + std::to_string(i) + " face", "face");
    const std::string problem = area_light_problem(s, s.area_lights[i]);
    if (!problem.empty()) bad_payload("AREALIGHTS: light " + std::to_string(i) + " " + problem);
  }
  for (size_t i = 0; i < s.materials.size(); ++i) {
    const int32_t texture = s.materials[i].texture;
    if (texture >= 0 && static_cast<size_t>(texture) >= s.textures.size())
      bad_payload("MATERIALS: material " + std::to_string(i) + " texture index " +
                  std::to_string(texture) + " >= texture count " +
                  std::to_string(s.textures.size()));
    if (texture >= 0 && s.texcoords.empty())
      bad_payload("MATERIALS: material " + std::to_string(i) + " has texture " +
                  std::to_string(texture) + " but no TEXCOORDS were sent");
  }
  // A smooth face interpolates vertex normals, so they must be there.
  for (size_t i = 0; i < s.face_smooth.size(); ++i)
    if (s.face_smooth[i] == 1 && s.vertex_normals.empty())
      bad_payload("FACESMOOTH: face " + std::to_string(i) +
                  " is smooth but no VERTEXNORMALS were sent");
}

}  // namespace dtracer
