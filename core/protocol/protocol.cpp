#include "core/protocol/protocol.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <limits>
#include <span>
#include <stdexcept>
#include <system_error>

#include "core/scene/scene.h"
#include "core/util/sha256.h"

namespace dtracer::protocol {
namespace {

// How a line continues after its word.
enum class Shape : uint8_t {
  kArgs,     // space-separated tokens only
  kPayload,  // tokens, then <LGT>, then LGT bytes after the line
  kText,     // optional free text: the rest of the line, spaces included
};

// What the grammar says about each code.
struct Spec {
  Code code;
  std::string_view word;
  Sender sender;
  Shape shape;
  uint8_t min_args;  // tokens between the word and <LGT>
  uint8_t max_args;
  std::string_view usage;  // for error texts
  bool payload() const { return shape == Shape::kPayload; }
  bool free_text() const { return shape == Shape::kText; }
};

constexpr Sender kC = Sender::kClient;
constexpr Sender kS = Sender::kServer;
constexpr Sender kE = Sender::kEither;
constexpr Shape kArgs = Shape::kArgs;
constexpr Shape kPay = Shape::kPayload;
constexpr Shape kText = Shape::kText;

constexpr std::array kSpecs = {
    Spec{Code::kOk, "OK", kE, kText, 0, 1, "OK [text]"},
    Spec{Code::kHello, "HELLO", kC, kArgs, 1, 2, "100 HELLO <version> [token]"},
    Spec{Code::kVertices, "VERTICES", kS, kPay, 2, 2, "200 VERTICES <packing> <raw> <LGT>"},
    Spec{Code::kVertexNormals, "VERTEXNORMALS", kS, kPay, 2, 2,
         "201 VERTEXNORMALS <packing> <raw> <LGT>"},
    Spec{Code::kFaces, "FACES", kS, kPay, 2, 2, "202 FACES <packing> <raw> <LGT>"},
    Spec{Code::kFaceNormals, "FACENORMALS", kS, kPay, 2, 2,
         "203 FACENORMALS <packing> <raw> <LGT>"},
    Spec{Code::kFaceMaterials, "FACEMATERIALS", kS, kPay, 2, 2,
         "204 FACEMATERIALS <packing> <raw> <LGT>"},
    Spec{Code::kMaterials, "MATERIALS", kS, kPay, 2, 2, "205 MATERIALS <packing> <raw> <LGT>"},
    Spec{Code::kLights, "LIGHTS", kS, kPay, 2, 2, "206 LIGHTS <packing> <raw> <LGT>"},
    Spec{Code::kAreaLights, "AREALIGHTS", kS, kPay, 2, 2, "207 AREALIGHTS <packing> <raw> <LGT>"},
    Spec{Code::kTexCoords, "TEXCOORDS", kS, kPay, 2, 2, "208 TEXCOORDS <packing> <raw> <LGT>"},
    Spec{Code::kTexture, "TEXTURE", kS, kPay, 6, 6,
         "209 TEXTURE <index> <W> <H> <srgb8|f32> <packing> <raw> <LGT>"},
    Spec{Code::kInit, "INIT", kS, kArgs, 4, 4, "210 INIT <W> <H> <BW> <BH>"},
    Spec{Code::kFaceSmooth, "FACESMOOTH", kS, kPay, 2, 2, "211 FACESMOOTH <packing> <raw> <LGT>"},
    Spec{Code::kScene, "SCENE", kS, kArgs, 1, 1, "212 SCENE <id>"},
    Spec{Code::kRender, "RENDER", kS, kArgs, 27, 27,
         "300 RENDER <frame> <W> <H> <BW> <BH> <px> <py> <pz> <tx> <ty> <tz> <ux> <uy> <uz> "
         "<fov> <rt|pt> <depth> <spp> <bounces> <psm> <ci> <time-limit> <range> <stop-range> "
         "<seed> <roulette> <target-error>"},
    Spec{Code::kMinima, "MINIMA", kS, kPay, 1, 1, "301 MINIMA <frame> <LGT>"},
    Spec{Code::kAssign, "ASSIGN", kS, kPay, 1, 1, "302 ASSIGN <frame> <LGT>"},
    Spec{Code::kCancel, "CANCEL", kS, kPay, 1, 1, "303 CANCEL <frame> <LGT>"},
    Spec{Code::kBlock, "BLOCK", kC, kPay, 3, 3, "400 BLOCK <frame> <block-index> <spp> <LGT>"},
    Spec{Code::kDone, "DONE", kC, kArgs, 1, 1, "401 DONE <frame>"},
    Spec{Code::kPilot, "PILOT", kC, kArgs, 3, 3, "402 PILOT <frame> <block-index> <metric>"},
    Spec{Code::kAlive, "ALIVE", kC, kArgs, 1, 1, "403 ALIVE <frame>"},
    Spec{Code::kHave, "HAVE", kC, kArgs, 1, 1, "404 HAVE <id>"},
    Spec{Code::kError, "ERROR", kE, kText, 0, 1, "500 ERROR <text>"},
    Spec{Code::kBadLine, "BADLINE", kE, kText, 0, 1, "501 BADLINE <text>"},
    Spec{Code::kBadPayload, "BADPAYLOAD", kE, kText, 0, 1, "502 BADPAYLOAD <text>"},
    Spec{Code::kBadSequence, "BADSEQUENCE", kE, kText, 0, 1, "503 BADSEQUENCE <text>"},
    Spec{Code::kBadVersion, "VERSION", kE, kText, 0, 1, "504 VERSION <text>"},
    Spec{Code::kBadAuth, "AUTH", kE, kText, 0, 1, "505 AUTH <text>"},
    Spec{Code::kLimit, "LIMIT", kE, kText, 0, 1, "506 LIMIT <text>"},
    Spec{Code::kQuit, "QUIT", kS, kText, 0, 1, "600 QUIT [text]"},
};

const Spec* find_spec(Code code) {
  for (const Spec& spec : kSpecs)
    if (spec.code == code) return &spec;
  return nullptr;
}

const Spec& spec_or_throw(Code code) {
  const Spec* spec = find_spec(code);
  if (spec == nullptr)
    throw std::invalid_argument("protocol: no message has code " +
                                std::to_string(static_cast<unsigned>(code)));
  return *spec;
}

bool is_printable(char c) {
  return c >= 0x20 && c <= 0x7e;
}

bool is_token(std::string_view s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](char c) { return is_printable(c) && c != ' '; });
}

// Peer bytes quoted in an error text: short, and safe to print or send back.
std::string quote(std::string_view bytes) {
  constexpr size_t kMaxQuoted = 48;
  std::string out = "\"";
  for (char c : bytes.substr(0, kMaxQuoted)) out += is_printable(c) && c != '"' ? c : '?';
  if (bytes.size() > kMaxQuoted) out += "...";
  return out + "\"";
}

std::string number_text(Code code) {
  return std::to_string(static_cast<unsigned>(code));
}

std::string name(Code code) {
  const std::string_view w = word(code);
  return w.empty() ? "code " + number_text(code) : std::string(w);
}

[[noreturn]] void bad_line(std::string text) {
  throw ProtocolError(Code::kBadLine, std::move(text));
}
[[noreturn]] void bad_payload(std::string text) {
  throw ProtocolError(Code::kBadPayload, std::move(text));
}
[[noreturn]] void over_limit(std::string text) {
  throw ProtocolError(Code::kLimit, std::move(text));
}

std::vector<std::string_view> split_tokens(std::string_view rest) {
  std::vector<std::string_view> tokens;
  if (rest.empty()) return tokens;
  size_t start = 0;
  while (true) {
    const size_t space = rest.find(' ', start);
    tokens.push_back(rest.substr(start, space - start));
    if (space == std::string_view::npos) break;
    start = space + 1;
  }
  for (std::string_view token : tokens)
    if (token.empty()) bad_line("empty token: tokens are separated by single spaces");
  return tokens;
}

void check_characters(std::string_view line) {
  for (size_t i = 0; i < line.size(); ++i) {
    if (is_printable(line[i])) continue;
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned char>(line[i]));
    bad_line("byte " + std::string(hex) + " at column " + std::to_string(i + 1) +
             " is not printable ASCII");
  }
}

Code parse_code(std::string_view token) {
  if (token == "OK") return Code::kOk;
  const bool three_digits =
      token.size() == 3 &&
      std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!three_digits)
    bad_line("expected a 3-digit code or OK at the start of the line, got " + quote(token));
  const std::optional<Code> code = code_from_number(std::stoul(std::string(token)));
  if (!code) bad_line("unknown code " + std::string(token));
  return *code;
}

size_t parse_length(std::string_view token, const Spec& spec, const Limits& limits) {
  const std::string what = std::string(spec.word) + " <LGT>: ";
  if (!token.empty() && token[0] == '-') bad_line(what + "negative payload length " + quote(token));
  if (!std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; }))
    bad_line(what + "payload length " + quote(token) + " is not a decimal number");
  uint64_t length = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), length);
  if (error == std::errc::result_out_of_range || length > limits.max_payload)
    over_limit(what + "payload length " + quote(token) + " exceeds the limit of " +
               std::to_string(limits.max_payload) + " bytes");
  return static_cast<size_t>(length);
}

struct ParsedLine {
  Message message;
  size_t payload_length = 0;
};

// Checks the word that follows a numeric code; returns the rest of the line.
std::string_view skip_word(std::string_view rest, const Spec& spec) {
  const size_t space = rest.find(' ');
  const std::string_view got = rest.substr(0, space);
  if (got != spec.word)
    bad_line("code " + number_text(spec.code) + " is " + std::string(spec.word) + ", not " +
             quote(got));
  return space == std::string_view::npos ? "" : rest.substr(space + 1);
}

// The tokens after the word: arity per the spec, then <LGT> if it has one.
void parse_tokens(std::string_view rest, const Spec& spec, const Limits& limits,
                  ParsedLine& parsed) {
  std::vector<std::string_view> tokens = split_tokens(rest);
  const size_t lgt = spec.payload() ? 1 : 0;
  if (tokens.size() < spec.min_args + lgt || tokens.size() > spec.max_args + lgt) {
    if (spec.payload() && tokens.size() == spec.min_args)
      bad_line(std::string(spec.word) + ": missing <LGT>");
    bad_line(std::string(spec.word) + ": wrong argument count " + std::to_string(tokens.size()) +
             ", expected \"" + std::string(spec.usage) + "\"");
  }
  if (spec.payload()) {
    parsed.payload_length = parse_length(tokens.back(), spec, limits);
    tokens.pop_back();
  }
  parsed.message.args.assign(tokens.begin(), tokens.end());
}

// One complete line (without its terminator) into a Message header.
ParsedLine parse_line(std::string_view line, const Limits& limits) {
  if (line.empty()) bad_line("empty line");
  check_characters(line);
  const size_t first_space = line.find(' ');
  ParsedLine parsed;
  parsed.message.code = parse_code(line.substr(0, first_space));
  const Spec& spec = *find_spec(parsed.message.code);
  std::string_view rest = first_space == std::string_view::npos ? "" : line.substr(first_space + 1);
  if (spec.code != Code::kOk) rest = skip_word(rest, spec);  // "OK" is code and word at once
  if (!spec.free_text()) {
    parse_tokens(rest, spec, limits, parsed);
  } else if (!rest.empty()) {
    parsed.message.args.emplace_back(rest);
  }
  return parsed;
}

// ---- Typed fields ----

template <typename T>
T parse_integer(std::string_view token, std::string_view what, std::string_view kind) {
  T value{};
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size())
    bad_line(std::string(what) + ": " + quote(token) + " is not " + std::string(kind));
  return value;
}

uint32_t parse_u32(std::string_view token, std::string_view what) {
  return parse_integer<uint32_t>(token, what, "an unsigned 32-bit integer");
}

template <typename T>
T parse_finite(std::string_view token, std::string_view what) {
  T value{};
  const auto [end, error] =
      std::from_chars(token.data(), token.data() + token.size(), value, std::chars_format::general);
  if (error != std::errc() || end != token.data() + token.size() || !std::isfinite(value))
    bad_line(std::string(what) + ": " + quote(token) + " is not a finite number");
  return value;
}

// Shortest text that reads back to the same bits (std::to_chars guarantees it).
template <typename T>
std::string float_text(T value) {
  std::array<char, 64> buffer;
  const auto [end, error] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), end);
}

uint32_t parse_at_most(std::string_view token, std::string_view what, uint32_t limit) {
  const uint32_t value = parse_u32(token, what);
  if (value > limit)
    over_limit(std::string(what) + ": " + std::to_string(value) + " exceeds the limit of " +
               std::to_string(limit));
  return value;
}

void check_block_pixels(uint32_t width, uint32_t height, std::string_view what) {
  const uint64_t pixels = uint64_t{width} * height;
  if (pixels > kMaxBlockPixels)
    over_limit(std::string(what) + " BW x BH: " + std::to_string(pixels) +
               " pixels exceed the limit of " + std::to_string(kMaxBlockPixels));
}

uint32_t parse_image_size(std::string_view token, std::string_view what) {
  const uint32_t value = parse_at_most(token, what, kMaxImageSide);
  if (value == 0) bad_line(std::string(what) + ": must be at least 1");
  return value;
}

void check_args(const Message& m, size_t count) {
  if (m.args.size() != count)
    bad_line(std::string(word(m.code)) + ": expected " + std::to_string(count) +
             " arguments, got " + std::to_string(m.args.size()));
}

std::string sanitized(std::string_view text, size_t max_bytes) {
  std::string out(text.substr(0, max_bytes));
  for (char& c : out)
    if (!is_printable(c)) c = '?';
  return out;
}

void add_vec3(std::vector<std::string>& args, const glm::vec3& v) {
  for (int i = 0; i < 3; ++i) args.push_back(float_text(v[i]));
}

glm::vec3 parse_vec3(const std::vector<std::string>& args, size_t first, std::string_view what) {
  static constexpr std::array<std::string_view, 3> kAxes = {"x", "y", "z"};
  glm::vec3 v;
  for (int i = 0; i < 3; ++i)
    v[i] =
        parse_finite<float>(args[first + i], "RENDER " + std::string(what) + std::string(kAxes[i]));
  return v;
}

// A camera that would make NaN rays is refused before anyone renders with it.
void check_camera(const CameraView& camera) {
  // The position is every camera ray's origin (the target only sets a direction).
  if (!within_coordinate_range(camera.position))
    bad_line("RENDER camera: position beyond +-1e18, where rays cannot be traced");
  const glm::dvec3 forward = glm::dvec3(camera.target) - glm::dvec3(camera.position);
  const double forward_length = glm::length(forward);
  const double up_length = glm::length(glm::dvec3(camera.up));
  if (!(forward_length > 0)) bad_line("RENDER camera: target equals position");
  if (!(up_length > 0)) bad_line("RENDER camera: up is the zero vector");
  const double sine =
      glm::length(glm::cross(forward / forward_length, glm::dvec3(camera.up) / up_length));
  if (!(sine > 1e-6)) bad_line("RENDER camera: up is parallel to the view direction");
  const float fov = camera.vertical_fov_degrees;
  if (!(fov > 0 && fov < 180))
    bad_line("RENDER fov: " + float_text(fov) + " is not in (0, 180) degrees");
}

// The checks above run in double; the client builds its rays in float, where
// a huge view vector overflows and a tiny up vector underflows to NaN rays.
// Build them as the client will and look at the image's corners.
void check_camera_rays(const RenderParams& p) {
  const CameraRays rays(p.camera, p.width, p.height);
  for (const float x : {0.0f, float(p.width)}) {
    for (const float y : {0.0f, float(p.height)}) {
      const glm::vec3 d = glm::normalize(rays.direction(x, y));
      if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z)) {
        bad_line(
            "RENDER camera: its rays are not finite in single precision (view or up "
            "vector too large or too small)");
      }
    }
  }
}

Algorithm parse_algorithm(std::string_view token) {
  if (token == "rt") return Algorithm::kRayTracing;
  if (token == "pt") return Algorithm::kPathTracing;
  bad_line("RENDER algorithm: " + quote(token) + " is neither rt nor pt");
}

Roulette parse_roulette(std::string_view token) {
  if (const std::optional<Roulette> r = value_named<Roulette>(kRouletteNames, token)) return *r;
  bad_line("RENDER roulette: " + quote(token) + " is not a roulette (" +
           name_list<Roulette>(kRouletteNames) + ")");
}

PilotMethod parse_pilot_method(std::string_view token) {
  if (const std::optional<PilotMethod> method = pilot_method_from_name(token)) return *method;
  bad_line("RENDER psm: " + quote(token) + " is not a sampling method (" + pilot_method_list() +
           ")");
}

}  // namespace

// ---- Codes ----

std::string_view word(Code code) {
  const Spec* spec = find_spec(code);
  return spec ? spec->word : std::string_view();
}

Sender sender(Code code) {
  return spec_or_throw(code).sender;
}
bool is_error(Code code) {
  return code >= Code::kError && code <= Code::kLimit;
}
bool has_payload(Code code) {
  return spec_or_throw(code).payload();
}
bool has_free_text(Code code) {
  return spec_or_throw(code).free_text();
}

std::optional<Code> code_from_number(unsigned number) {
  // kOk (0) is the word OK on the wire, never a number.
  if (number == 0) return std::nullopt;
  const Code code = static_cast<Code>(number);
  if (find_spec(code) == nullptr) return std::nullopt;
  return code;
}

ProtocolError::ProtocolError(Code reply, std::string what)
    : InputError(std::move(what)), reply_(reply) {}
PeerError::PeerError(Code code, std::string what) : InputError(std::move(what)), code_(code) {}

// ---- Formatting ----

std::string format_header(Code code, const std::vector<std::string>& args, size_t payload_size) {
  const Spec& spec = spec_or_throw(code);
  const std::string what = "protocol: " + std::string(spec.word) + ": ";
  if (args.size() < spec.min_args || args.size() > spec.max_args)
    throw std::invalid_argument(what + "wrong argument count, expected \"" +
                                std::string(spec.usage) + "\"");
  if (!spec.payload() && payload_size != 0)
    throw std::invalid_argument(what + "this message has no payload");
  std::string line = code == Code::kOk ? "OK" : number_text(code) + " " + std::string(spec.word);
  for (const std::string& arg : args) {
    const bool valid =
        spec.free_text() ? std::all_of(arg.begin(), arg.end(), is_printable) : is_token(arg);
    if (!valid) throw std::invalid_argument(what + "bad argument " + quote(arg));
    if (!arg.empty()) line += " " + arg;
  }
  if (spec.payload()) line += " " + std::to_string(payload_size);
  return line + "\n";
}

std::string format_header(const Message& m) {
  return format_header(m.code, m.args, m.payload.size());
}

std::string format(const Message& m) {
  return format_header(m) + m.payload;
}

// ---- Parsing ----

MessageParser::MessageParser(Limits limits) : limits_(limits) {}

void MessageParser::feed(std::string_view bytes) {
  try {
    while (!bytes.empty() && state_ != State::kFailed)
      bytes.remove_prefix(state_ == State::kLine ? feed_line(bytes) : feed_payload(bytes));
  } catch (const ProtocolError& e) {
    // Place the problem in the stream, as every InputError does.
    error_.emplace(e.reply(), "byte " + std::to_string(offset_) + ": " + e.what());
    state_ = State::kFailed;
    line_ = std::string();
    current_ = Message();
  }
}

size_t MessageParser::feed_line(std::string_view bytes) {
  const size_t newline = bytes.find('\n');
  const size_t take = newline == std::string_view::npos ? bytes.size() : newline;
  // +1: a line of max_line bytes may still be followed by "\r\n".
  if (line_.size() + take > limits_.max_line + 1) over_limit_line();
  line_.append(bytes.data(), take);
  if (newline == std::string_view::npos) {
    // Only a '\r' may follow max_line bytes; anything else is already too long.
    if (line_.size() > limits_.max_line && line_.back() != '\r') over_limit_line();
    return take;
  }
  finish_line();
  return take + 1;
}

void MessageParser::over_limit_line() const {
  over_limit("line longer than the limit of " + std::to_string(limits_.max_line) +
             " bytes: " + quote(line_));
}

void MessageParser::finish_line() {
  header_bytes_ = line_.size() + 1;
  if (!line_.empty() && line_.back() == '\r') line_.pop_back();
  if (line_.size() > limits_.max_line) over_limit_line();
  ParsedLine parsed = parse_line(line_, limits_);
  line_.clear();
  current_ = std::move(parsed.message);
  payload_size_ = parsed.payload_length;
  state_ = State::kPayload;
  if (payload_size_ == 0) complete();
}

size_t MessageParser::feed_payload(std::string_view bytes) {
  std::string& payload = current_.payload;
  const size_t take = std::min(payload_size_ - payload.size(), bytes.size());
  // Grow with the bytes that actually arrived, never past the announced size:
  // an LGT alone (already checked against the limit) reserves nothing.
  const size_t needed = payload.size() + take;
  if (needed > payload.capacity())
    payload.reserve(std::min(payload_size_, std::max(needed, 2 * payload.capacity())));
  payload.append(bytes.data(), take);
  if (payload.size() == payload_size_) complete();
  return take;
}

void MessageParser::complete() {
  const size_t wire_bytes = header_bytes_ + current_.payload.size();
  ready_.emplace_back(std::move(current_), wire_bytes);
  queued_bytes_ += wire_bytes;
  offset_ += wire_bytes;
  current_ = Message();
  state_ = State::kLine;
}

size_t MessageParser::partial_bytes() const {
  switch (state_) {
    case State::kLine:
      return line_.size();
    case State::kPayload:
      return header_bytes_ + current_.payload.size();
    case State::kFailed:
      break;
  }
  return 0;
}

std::optional<Message> MessageParser::next() {
  if (!ready_.empty()) {
    auto [message, wire_bytes] = std::move(ready_.front());
    ready_.pop_front();
    queued_bytes_ -= wire_bytes;
    return std::move(message);
  }
  if (error_) throw *error_;
  return std::nullopt;
}

// ---- Payload encoding ----

void PayloadWriter::u32(uint32_t v) {
  for (int shift = 0; shift < 32; shift += 8)
    bytes_.push_back(static_cast<char>((v >> shift) & 0xff));
}

void PayloadWriter::f32(float v) {
  u32(std::bit_cast<uint32_t>(v));
}

namespace {

// The wire is little-endian: on a little-endian host an array's bytes are
// the wire's bytes.
constexpr bool kWireOrder = std::endian::native == std::endian::little;

template <typename Word>
void append_words(std::string& bytes, std::span<const Word> values) {
  static_assert(sizeof(Word) == 4);
  const size_t at = bytes.size();
  bytes.resize(at + 4 * values.size());
  if constexpr (kWireOrder) {
    if (!values.empty()) std::memcpy(bytes.data() + at, values.data(), 4 * values.size());
  } else {
    for (size_t i = 0; i < values.size(); ++i) {
      const uint32_t v = std::bit_cast<uint32_t>(values[i]);
      for (int b = 0; b < 4; ++b) bytes[at + 4 * i + b] = static_cast<char>((v >> (8 * b)) & 0xff);
    }
  }
}

template <typename Word>
void copy_words(std::string_view bytes, size_t at, std::span<Word> out) {
  if constexpr (kWireOrder) {
    if (!out.empty()) std::memcpy(out.data(), bytes.data() + at, 4 * out.size());
  } else {
    for (size_t i = 0; i < out.size(); ++i) {
      uint32_t v = 0;
      for (int b = 0; b < 4; ++b)
        v |= uint32_t{static_cast<uint8_t>(bytes[at + 4 * i + b])} << (8 * b);
      out[i] = std::bit_cast<Word>(v);
    }
  }
}

}  // namespace

void PayloadWriter::u32s(std::span<const uint32_t> values) {
  append_words(bytes_, values);
}

void PayloadWriter::f32s(std::span<const float> values) {
  append_words(bytes_, values);
}

void PayloadReader::need(size_t n) const {
  if (remaining() < n) bad_payload(std::string(what_) + ": payload ends in the middle of a record");
}

uint8_t PayloadReader::u8() {
  need(1);
  return static_cast<uint8_t>(bytes_[pos_++]);
}

uint32_t PayloadReader::u32() {
  need(4);
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<uint8_t>(bytes_[pos_++])} << (8 * i);
  return v;
}

float PayloadReader::f32() {
  return std::bit_cast<float>(u32());
}

void PayloadReader::u32s(std::span<uint32_t> out) {
  need(4 * out.size());
  copy_words(bytes_, pos_, out);
  pos_ += 4 * out.size();
}

void PayloadReader::f32s(std::span<float> out) {
  need(4 * out.size());
  copy_words(bytes_, pos_, out);
  pos_ += 4 * out.size();
}

// ---- Typed messages ----

void expect_code(const Message& m, Code expected) {
  if (m.code == expected) return;
  const std::string got = m.code == Code::kOk ? "OK" : number_text(m.code) + " " + name(m.code);
  if (is_error(m.code)) {
    const std::string text(free_text(m));
    throw PeerError(m.code, "peer sent " + got + (text.empty() ? "" : ": " + text));
  }
  throw ProtocolError(Code::kBadSequence,
                      "expected " + std::string(word(expected)) + ", got " + got);
}

Message make_ok(std::string_view text) {
  Message m{Code::kOk, {}, {}};
  if (!text.empty()) m.args.push_back(sanitized(text, kMaxErrorText));
  return m;
}

void expect_ok(const Message& m) {
  expect_code(m, Code::kOk);
}

Message make_hello(std::string_view token, int version) {
  Message m{Code::kHello, {std::to_string(version)}, {}};
  if (!token.empty()) m.args.emplace_back(token);
  return m;
}

Hello parse_hello(const Message& m) {
  expect_code(m, Code::kHello);
  if (m.args.empty() || m.args.size() > 2) bad_line("HELLO: expected <version> [token]");
  Hello hello;
  hello.version = parse_integer<int>(m.args[0], "HELLO version", "an integer");
  if (m.args.size() == 2) hello.token = m.args[1];
  return hello;
}

Message make_init(const RenderParams& params) {
  return Message{Code::kInit,
                 {std::to_string(params.width), std::to_string(params.height),
                  std::to_string(params.block_width), std::to_string(params.block_height)},
                 {}};
}

InitInfo parse_init(const Message& m) {
  expect_code(m, Code::kInit);
  check_args(m, 4);
  InitInfo info;
  info.width = parse_image_size(m.args[0], "INIT W");
  info.height = parse_image_size(m.args[1], "INIT H");
  info.block_width = parse_image_size(m.args[2], "INIT BW");
  info.block_height = parse_image_size(m.args[3], "INIT BH");
  check_block_pixels(info.block_width, info.block_height, "INIT");
  return info;
}

Message make_render(const RenderJob& job) {
  const RenderParams& p = job.params;
  std::vector<std::string> args = {std::to_string(job.frame), std::to_string(p.width),
                                   std::to_string(p.height), std::to_string(p.block_width),
                                   std::to_string(p.block_height)};
  add_vec3(args, p.camera.position);
  add_vec3(args, p.camera.target);
  add_vec3(args, p.camera.up);
  args.push_back(float_text(p.camera.vertical_fov_degrees));
  args.push_back(p.algorithm == Algorithm::kPathTracing ? "pt" : "rt");
  args.push_back(std::to_string(p.depth));
  args.push_back(std::to_string(p.spp));
  args.push_back(std::to_string(p.bounces));
  args.push_back(std::string(pilot_method_name(p.pilot)));
  args.push_back(float_text(p.confidence));
  args.push_back(float_text(p.time_limit));
  args.push_back(float_text(p.range));
  args.push_back(float_text(p.stop_range));
  args.push_back(std::to_string(p.seed));
  args.push_back(std::string(name_of<Roulette>(kRouletteNames, p.roulette)));
  args.push_back(float_text(p.target_error));
  return Message{Code::kRender, std::move(args), {}};
}

RenderJob parse_render(const Message& m) {
  expect_code(m, Code::kRender);
  check_args(m, 27);
  const std::vector<std::string>& a = m.args;
  RenderJob job;
  RenderParams& p = job.params;
  job.frame = parse_u32(a[0], "RENDER frame");
  p.width = parse_image_size(a[1], "RENDER W");
  p.height = parse_image_size(a[2], "RENDER H");
  p.block_width = parse_image_size(a[3], "RENDER BW");
  p.block_height = parse_image_size(a[4], "RENDER BH");
  check_block_pixels(p.block_width, p.block_height, "RENDER");
  p.camera.position = parse_vec3(a, 5, "p");
  p.camera.target = parse_vec3(a, 8, "t");
  p.camera.up = parse_vec3(a, 11, "u");
  p.camera.vertical_fov_degrees = parse_finite<float>(a[14], "RENDER fov");
  check_camera(p.camera);
  p.algorithm = parse_algorithm(a[15]);
  p.depth = parse_at_most(a[16], "RENDER depth", kMaxDepth);
  p.spp = parse_at_most(a[17], "RENDER spp", kMaxSpp);
  if (p.spp == 0) bad_line("RENDER spp: must be at least 1");
  p.bounces = parse_at_most(a[18], "RENDER bounces", kMaxBounces);
  p.pilot = parse_pilot_method(a[19]);
  p.confidence = parse_finite<double>(a[20], "RENDER ci");
  if (!(p.confidence > 0 && p.confidence < 1))
    bad_line("RENDER ci: " + a[20] + " is not in (0, 1)");
  p.time_limit = parse_finite<double>(a[21], "RENDER time-limit");
  if (p.time_limit < 0) bad_line("RENDER time-limit: " + a[21] + " is negative");
  p.range = parse_finite<float>(a[22], "RENDER range");
  if (!(p.range > 0)) bad_line("RENDER range: " + a[22] + " is not positive");
  p.stop_range = parse_finite<float>(a[23], "RENDER stop-range");
  if (!(p.stop_range > 0)) bad_line("RENDER stop-range: " + a[23] + " is not positive");
  p.seed = parse_integer<uint64_t>(a[24], "RENDER seed", "an unsigned 64-bit integer");
  p.roulette = parse_roulette(a[25]);
  p.target_error = parse_finite<double>(a[26], "RENDER target-error");
  if (p.target_error < 0) bad_line("RENDER target-error: " + a[26] + " is negative");
  check_camera_rays(p);
  return job;
}

namespace {

// Every pixel's sample count when they are all the same, else 0 (BLOCK's
// `spp` argument: then the counts travel per pixel).
uint32_t uniform_samples(const std::vector<uint32_t>& samples) {
  if (samples.empty() || samples.front() == 0) return 0;
  for (uint32_t n : samples) {
    if (n != samples.front()) return 0;
  }
  return samples.front();
}

// What a BLOCK's payload carries after the radiance (12 bytes a pixel), by
// its spp argument: the counts when they differ (spp 0), the variances unless
// every pixel has one sample.
struct BlockLayout {
  bool counts, variances;
  explicit BlockLayout(uint32_t spp) : counts(spp == 0), variances(spp != 1) {}
  uint64_t bytes_per_pixel() const { return 12 + 4 * uint64_t{counts} + 4 * uint64_t{variances}; }
};

}  // namespace

Message make_block(const BlockResult& result) {
  if (result.rgb.size() != 3 * result.samples.size() ||
      result.variance.size() != result.samples.size())
    throw std::invalid_argument(
        "protocol: BLOCK: rgb must hold 3 floats and variance 1 per sample count");
  const uint32_t spp = uniform_samples(result.samples);
  const BlockLayout layout(spp);
  if (!layout.variances && std::any_of(result.variance.begin(), result.variance.end(),
                                       [](float v) { return v != 0.0f; }))
    throw std::invalid_argument("protocol: BLOCK: a pixel of one sample has no variance (0)");
  PayloadWriter writer(layout.bytes_per_pixel() * result.samples.size());
  writer.f32s(result.rgb);
  if (layout.counts) writer.u32s(result.samples);
  if (layout.variances) writer.f32s(result.variance);  // one sample per pixel: no estimate, all 0
  return Message{Code::kBlock,
                 {std::to_string(result.frame), std::to_string(result.block), std::to_string(spp)},
                 writer.take()};
}

namespace {

// A block index as BLOCK and PILOT carry it: a number below the grid's count.
uint32_t parse_block_index(const std::string& token, const std::string& word,
                           const BlockGrid& grid) {
  const uint32_t block = parse_u32(token, word + " block-index");
  if (block >= grid.block_count())
    bad_line(word + " block-index: " + token + " is not below the block count " +
             std::to_string(grid.block_count()));
  return block;
}

// The index of the first value that is not finite and >= 0 (NaN, an
// infinity, a negative; -0 passes, as -0 >= 0), or values.size(). Tested on
// the bits (a finite non-negative float's are at most FLT_MAX's), so that a
// run's check has no branch and vectorizes: value by value, it was half of
// the server's time to parse a 640x480 frame's blocks
// (BM_ParseAndAssembleWhitted640x480, docs/performance.md).
size_t first_invalid(std::span<const float> values) {
  constexpr uint32_t kMaxBits = std::bit_cast<uint32_t>(std::numeric_limits<float>::max());
  constexpr uint32_t kNegativeZeroBits = std::bit_cast<uint32_t>(-0.0f);
  const auto invalid = [](float v) {
    const uint32_t bits = std::bit_cast<uint32_t>(v);
    return static_cast<uint32_t>(bits > kMaxBits) &
           static_cast<uint32_t>(bits != kNegativeZeroBits);
  };
  constexpr size_t kRun = 64;
  for (size_t start = 0; start < values.size(); start += kRun) {
    const size_t end = std::min(values.size(), start + kRun);
    uint32_t any = 0;
    for (size_t i = start; i < end; ++i) any |= invalid(values[i]);
    if (any == 0) continue;
    for (size_t i = start; i < end; ++i) {
      if (invalid(values[i])) return i;
    }
  }
  return values.size();
}

}  // namespace

BlockResult parse_block(const Message& m, const BlockGrid& grid) {
  expect_code(m, Code::kBlock);
  check_args(m, 3);
  BlockResult result;
  result.frame = parse_u32(m.args[0], "BLOCK frame");
  result.block = parse_block_index(m.args[1], "BLOCK", grid);
  const uint32_t spp = parse_u32(m.args[2], "BLOCK spp");
  const Block block = grid.block(result.block);
  const std::string what = "BLOCK " + m.args[1];
  const uint64_t pixels = block.pixel_count();
  const BlockLayout layout(spp);
  const uint64_t bytes_per_pixel = layout.bytes_per_pixel();
  if (m.payload.size() != bytes_per_pixel * pixels)
    bad_payload(what + ": payload length " + std::to_string(m.payload.size()) + ", expected " +
                std::to_string(bytes_per_pixel * pixels) + " for a " + std::to_string(block.width) +
                "x" + std::to_string(block.height) + " block of spp " + m.args[2] + " (" +
                std::to_string(bytes_per_pixel) + " bytes per pixel)");
  PayloadReader reader(m.payload, what);
  result.rgb.resize(3 * pixels);
  reader.f32s(result.rgb);
  if (const size_t i = first_invalid(result.rgb); i < result.rgb.size())
    bad_payload(what + ": radiance " + float_text(result.rgb[i]) + " of pixel " +
                std::to_string(i / 3) + " channel " + std::to_string(i % 3) +
                " is not finite and >= 0");
  result.samples.assign(pixels, spp);
  if (layout.counts) reader.u32s(result.samples);
  result.variance.assign(pixels, 0.0f);
  if (!layout.variances) return result;  // all 0: nothing to check
  reader.f32s(result.variance);
  if (const size_t i = first_invalid(result.variance); i < pixels)
    bad_payload(what + ": variance " + float_text(result.variance[i]) + " of pixel " +
                std::to_string(i) + " is not finite and >= 0");
  for (size_t i = 0; i < pixels; ++i) {
    const float v = result.variance[i];
    if (v > 0 && result.samples[i] < 2)
      bad_payload(what + ": variance " + float_text(v) + " of pixel " + std::to_string(i) +
                  " from " + std::to_string(result.samples[i]) +
                  " sample(s): an estimate needs two (send 0)");
  }
  return result;
}

Message make_pilot(const PilotResult& pilot) {
  return Message{
      Code::kPilot,
      {std::to_string(pilot.frame), std::to_string(pilot.block), float_text(pilot.metric)},
      {}};
}

PilotResult parse_pilot(const Message& m, const BlockGrid& grid) {
  expect_code(m, Code::kPilot);
  check_args(m, 3);
  PilotResult pilot;
  pilot.frame = parse_u32(m.args[0], "PILOT frame");
  pilot.block = parse_block_index(m.args[1], "PILOT", grid);
  pilot.metric = parse_finite<double>(m.args[2], "PILOT metric");
  if (pilot.metric < 0) bad_line("PILOT metric: " + m.args[2] + " is negative");
  return pilot;
}

Message make_minima(const Minima& minima) {
  PayloadWriter writer(4 * minima.per_block.size());
  writer.u32s(minima.per_block);
  return Message{Code::kMinima, {std::to_string(minima.frame)}, writer.take()};
}

Minima parse_minima(const Message& m, const BlockGrid& grid, uint32_t spp) {
  expect_code(m, Code::kMinima);
  check_args(m, 1);
  Minima minima;
  minima.frame = parse_u32(m.args[0], "MINIMA frame");
  if (m.payload.size() != 4ull * grid.block_count())
    bad_payload("MINIMA: payload length " + std::to_string(m.payload.size()) + ", expected " +
                std::to_string(4ull * grid.block_count()) + " (4 bytes for each of " +
                std::to_string(grid.block_count()) + " blocks)");
  PayloadReader reader(m.payload, "MINIMA");
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    const uint32_t n = reader.u32();
    if (n == 0 || n > spp)
      bad_payload("MINIMA: block " + std::to_string(b) + " minimum " + std::to_string(n) +
                  " is not within 1.." + std::to_string(spp));
    minima.per_block.push_back(n);
  }
  return minima;
}

uint32_t frame_number(const Message& m) {
  const std::string what = std::string(word(m.code)) + " frame";
  if (m.args.empty()) bad_line(what + ": missing");
  return parse_u32(m.args[0], what);
}

namespace {

Message make_block_list(Code code, const BlockList& list) {
  PayloadWriter writer(4 * list.blocks.size());
  writer.u32s(list.blocks);
  return Message{code, {std::to_string(list.frame)}, writer.take()};
}

BlockList parse_block_list(const Message& m, Code code, const BlockGrid& grid) {
  expect_code(m, code);
  check_args(m, 1);
  const std::string name(word(code));
  BlockList list;
  list.frame = parse_u32(m.args[0], name + " frame");
  if (m.payload.empty() || m.payload.size() % 4 != 0)
    bad_payload(name + ": payload length " + std::to_string(m.payload.size()) +
                " is not a positive multiple of 4 (one u32 per block)");
  PayloadReader reader(m.payload, name);
  while (reader.remaining() > 0) {
    const uint32_t b = reader.u32();
    if (b >= grid.block_count())
      bad_payload(name + ": block " + std::to_string(b) + " is not below the block count " +
                  std::to_string(grid.block_count()));
    if (!list.blocks.empty() && b <= list.blocks.back())
      bad_payload(name + ": block " + std::to_string(b) + " after block " +
                  std::to_string(list.blocks.back()) + " (blocks go in increasing order)");
    list.blocks.push_back(b);
  }
  return list;
}

std::string parse_scene_id(const Message& m, Code code) {
  expect_code(m, code);
  check_args(m, 1);
  if (!is_sha256_hex(m.args[0]))
    bad_line(std::string(word(code)) + " id: " + quote(m.args[0]) +
             " is not 64 lowercase hex digits (a SHA-256)");
  return m.args[0];
}

}  // namespace

Message make_assign(const BlockList& list) {
  return make_block_list(Code::kAssign, list);
}
Message make_cancel(const BlockList& list) {
  return make_block_list(Code::kCancel, list);
}
BlockList parse_assign(const Message& m, const BlockGrid& grid) {
  return parse_block_list(m, Code::kAssign, grid);
}
BlockList parse_cancel(const Message& m, const BlockGrid& grid) {
  return parse_block_list(m, Code::kCancel, grid);
}

Message make_scene(std::string_view id) {
  return Message{Code::kScene, {std::string(id)}, {}};
}
std::string parse_scene(const Message& m) {
  return parse_scene_id(m, Code::kScene);
}
Message make_have(std::string_view id) {
  return Message{Code::kHave, {std::string(id)}, {}};
}
std::string parse_have(const Message& m) {
  return parse_scene_id(m, Code::kHave);
}

Message make_alive(uint32_t frame) {
  return Message{Code::kAlive, {std::to_string(frame)}, {}};
}

Message make_done(uint32_t frame) {
  return Message{Code::kDone, {std::to_string(frame)}, {}};
}

uint32_t parse_done(const Message& m) {
  expect_code(m, Code::kDone);
  check_args(m, 1);
  return parse_u32(m.args[0], "DONE frame");
}

Message make_error(Code code, std::string_view text) {
  if (!is_error(code))
    throw std::invalid_argument("protocol: make_error: " + number_text(code) +
                                " is not a 5xx code");
  Message m{code, {}, {}};
  if (!text.empty()) m.args.push_back(sanitized(text, kMaxErrorText));
  return m;
}

Message make_error(const ProtocolError& error) {
  return make_error(error.reply(), error.what());
}

Message make_quit(std::string_view text) {
  Message m{Code::kQuit, {}, {}};
  if (!text.empty()) m.args.push_back(sanitized(text, kMaxErrorText));
  return m;
}

std::string_view free_text(const Message& m) {
  const Spec* spec = find_spec(m.code);
  if (spec == nullptr || !spec->free_text() || m.args.empty()) return {};
  return m.args[0];
}

}  // namespace dtracer::protocol
