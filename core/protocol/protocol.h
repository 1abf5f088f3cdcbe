// The display server <-> compute client wire protocol (docs/protocol.md), sans
// IO: this file turns messages into bytes and bytes into messages, and knows
// nothing of sockets. The Asio layer feeds received bytes to a MessageParser,
// writes format() (or format_header() + payload) to the socket, and decides
// what to send when; every peer input is validated here before anyone uses it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

// camera_ray.h (via render_params.h) uses glm::radians without including it.
#include <glm/trigonometric.hpp>

#include "core/frame/block_grid.h"
#include "core/frame/render_params.h"
#include "core/util/error.h"

namespace dtracer::protocol {

inline constexpr int kVersion = 3;

// The numeric code of a line; kOk is the line "OK", which has no number.
enum class Code : uint16_t {
  kOk = 0,
  kHello = 100,
  kVertices = 200,
  kVertexNormals = 201,
  kFaces = 202,
  kFaceNormals = 203,
  kFaceMaterials = 204,
  kMaterials = 205,
  kLights = 206,
  kAreaLights = 207,
  kTexCoords = 208,
  kTexture = 209,
  kInit = 210,
  kFaceSmooth = 211,
  kScene = 212,
  kRender = 300,
  kMinima = 301,
  kAssign = 302,
  kCancel = 303,
  kBlock = 400,
  kDone = 401,
  kPilot = 402,
  kAlive = 403,
  kHave = 404,
  kError = 500,
  kBadLine = 501,
  kBadPayload = 502,
  kBadSequence = 503,
  kBadVersion = 504,
  kBadAuth = 505,
  kLimit = 506,
  kQuit = 600,
};

enum class Sender : uint8_t { kClient, kServer, kEither };

// The line's word ("VERTICES"; "OK" for kOk); empty for a value that is no code.
std::string_view word(Code code);
Sender sender(Code code);
bool is_error(Code code);       // 500..506
bool has_payload(Code code);    // the line ends with <LGT> and LGT bytes follow
bool has_free_text(Code code);  // OK, 5xx, QUIT: the rest of the line is text
std::optional<Code> code_from_number(unsigned number);

// One line plus its payload. `args` excludes the code, the word and LGT; for
// OK, 5xx and QUIT it holds at most one element, the free text (may contain
// spaces). `payload` is empty unless has_payload(code).
struct Message {
  Code code = Code::kOk;
  std::vector<std::string> args;
  std::string payload;
  bool operator==(const Message&) const = default;
};

struct Limits {
  size_t max_line = 4096;           // bytes of a line, not counting "\n" or "\r\n"
  size_t max_payload = 1ull << 30;  // bytes of one payload
};

// Bad peer input. reply() is the 5xx code to send back before closing;
// what() names the message, the field and the problem.
class ProtocolError : public InputError {
 public:
  ProtocolError(Code reply, std::string what);
  Code reply() const { return reply_; }

 private:
  Code reply_;
};

// The peer sent a 5xx where another message was expected: it is closing, so
// nothing is sent back. code() is its code, what() includes its text.
class PeerError : public InputError {
 public:
  PeerError(Code code, std::string what);
  Code code() const { return code_; }

 private:
  Code code_;
};

// The exact bytes on the wire. Throws std::invalid_argument for a message that
// breaks the grammar (wrong arity, a space or control byte in a token, a
// payload on a line that has none): those are bugs of the sender, not input.
std::string format(const Message& m);
// Just the line, "\n" included: lets a writer send a large payload from the
// Message itself (scatter/gather) instead of a copy. format = header + payload.
std::string format_header(const Message& m);
// The same line for a message with these args and a payload of `payload_size`
// bytes that the caller holds elsewhere.
std::string format_header(Code code, const std::vector<std::string>& args, size_t payload_size);

// Incremental parser: feed() any split of the byte stream, then drain next().
// It checks the code, the word, the arity and LGT (against Limits, before any
// payload memory is reserved); typed parse_* functions check the values.
// Memory held is bounded by max_line + the payload actually received (plus
// complete messages not yet taken). The first error is sticky: next() returns
// the messages before it, then throws it on every call; later input is ignored.
class MessageParser {
 public:
  explicit MessageParser(Limits limits = {});
  void feed(std::string_view bytes);
  std::optional<Message> next();  // nullopt: need more bytes
  // Bytes fed that belong to messages next() has not returned yet.
  size_t buffered() const { return queued_bytes_ + partial_bytes(); }
  const Limits& limits() const { return limits_; }
  // Tightens or relaxes the payload limit for the messages still to come
  // (a server allows none before HELLO).
  void set_max_payload(size_t bytes) { limits_.max_payload = bytes; }

 private:
  enum class State : uint8_t { kLine, kPayload, kFailed };
  size_t feed_line(std::string_view bytes);
  size_t feed_payload(std::string_view bytes);
  [[noreturn]] void over_limit_line() const;
  void finish_line();
  void complete();
  size_t partial_bytes() const;

  Limits limits_;
  State state_ = State::kLine;
  std::string line_;                              // the line so far, without "\n"
  Message current_;                               // header parsed, payload arriving
  size_t header_bytes_ = 0;                       // wire bytes of current_'s line
  size_t payload_size_ = 0;                       // announced LGT of current_
  uint64_t offset_ = 0;                           // stream offset of the line being read
  std::deque<std::pair<Message, size_t>> ready_;  // with their wire sizes
  size_t queued_bytes_ = 0;
  std::optional<ProtocolError> error_;
};

// ---- Little-endian payload encoding (float32 IEEE, uint32, int32, uint8) ----

class PayloadWriter {
 public:
  explicit PayloadWriter(size_t reserve_bytes = 0) { bytes_.reserve(reserve_bytes); }
  void u8(uint8_t v) { bytes_.push_back(static_cast<char>(v)); }
  void u32(uint32_t v);
  void i32(int32_t v) { u32(static_cast<uint32_t>(v)); }
  void f32(float v);
  // Whole arrays at once: a BLOCK's radiance is a quarter of a million
  // words a frame at 640x480, which went byte by byte at 8 % of a client's
  // time in the 1-spp animation.
  void u32s(std::span<const uint32_t> values);
  void f32s(std::span<const float> values);
  std::string take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

// Reads what PayloadWriter wrote; reading past the end throws 502 naming `what`.
class PayloadReader {
 public:
  PayloadReader(std::string_view bytes, std::string_view what) : bytes_(bytes), what_(what) {}
  uint8_t u8();
  uint32_t u32();
  int32_t i32() { return static_cast<int32_t>(u32()); }
  float f32();
  // Fills `out` from the next 4 * out.size() bytes.
  void u32s(std::span<uint32_t> out);
  void f32s(std::span<float> out);
  size_t remaining() const { return bytes_.size() - pos_; }

 private:
  void need(size_t n) const;
  std::string_view bytes_;
  std::string_view what_;
  size_t pos_ = 0;
};

// ---- Typed messages: make_* builds one, parse_* validates one ----
// A parse_* given a 5xx throws PeerError; given any other code than its own,
// 503 BADSEQUENCE (not the message expected here), so a peer that must send X
// next can be read with parse_X directly; where several codes may come (a
// client awaiting RENDER may get QUIT), dispatch on m.code first. Bad values
// throw 501 BADLINE (line arguments) or 502 BADPAYLOAD, sizes beyond a limit
// 506 LIMIT. Every text names the message, the field and the problem.

Message make_ok(std::string_view text = {});
// Throws unless m is OK (PeerError for a 5xx, else 503), as parse_* do.
void expect_ok(const Message& m);
void expect_code(const Message& m, Code expected);

struct Hello {
  int version = kVersion;
  std::string token;  // empty: none sent
};
Message make_hello(std::string_view token = {}, int version = kVersion);
// Returns what the client sent; the caller compares version (504) and token (505).
Hello parse_hello(const Message& m);

// 210 INIT: the scene is complete; image and block size the client prepares for.
struct InitInfo {
  uint32_t width = 0, height = 0, block_width = 0, block_height = 0;
  BlockGrid grid() const { return BlockGrid(width, height, block_width, block_height); }
  bool operator==(const InitInfo&) const = default;
};
Message make_init(const RenderParams& params);
InitInfo parse_init(const Message& m);

// 300 RENDER: a frame's parameters. The blocks to render come in ASSIGNs.
struct RenderJob {
  uint32_t frame = 0;
  RenderParams params;
};
Message make_render(const RenderJob& job);
RenderJob parse_render(const Message& m);

// The frame a frame's message names (its first argument: MINIMA, ASSIGN,
// CANCEL, BLOCK, PILOT, DONE, ALIVE), read before the full check, which needs
// that frame's block grid. 501 if it is no number.
uint32_t frame_number(const Message& m);

// 302 ASSIGN (render these blocks) and 303 CANCEL (drop these blocks): blocks
// of a frame, at least one, in increasing order.
struct BlockList {
  uint32_t frame = 0;
  std::vector<uint32_t> blocks;
  bool operator==(const BlockList&) const = default;
};
Message make_assign(const BlockList& list);
Message make_cancel(const BlockList& list);
// Checks every index against `grid` (the frame's), the order and the count.
BlockList parse_assign(const Message& m, const BlockGrid& grid);
BlockList parse_cancel(const Message& m, const BlockGrid& grid);

// One image block: `rgb` is w*h*3 linear radiance, `samples` w*h sample counts,
// `variance` w*h estimated variances of the pixel means (summed over R, G, B;
// core/frame/error_estimate.h), all row-major over the block's clipped size.
struct BlockResult {
  uint32_t frame = 0;
  uint32_t block = 0;
  std::vector<float> rgb;
  std::vector<uint32_t> samples;
  std::vector<float> variance;
  bool operator==(const BlockResult&) const = default;
};
// The counts travel only when they differ between pixels (BLOCK's spp
// argument is 0 then, else every pixel's count), and the variances only when
// some pixel has two samples or more: a frame of 1 spp sends 12 bytes a
// pixel, a fixed frame of more 16, others 20.
Message make_block(const BlockResult& result);
// Checks the block index against `grid`, the payload size against that block,
// every radiance and variance value finite and >= 0, and the variance 0 where
// a pixel has fewer than two samples. Frame and ownership are the caller's to
// check (it knows the current frame and whom it gave the block).
BlockResult parse_block(const Message& m, const BlockGrid& grid);

// 402 PILOT: a block's pilot metric (adaptive methods snr and contrast).
struct PilotResult {
  uint32_t frame = 0;
  uint32_t block = 0;
  double metric = 0.0;  // finite, >= 0
  bool operator==(const PilotResult&) const = default;
};
Message make_pilot(const PilotResult& pilot);
PilotResult parse_pilot(const Message& m, const BlockGrid& grid);

// 301 MINIMA: every block's minimum samples per pixel, from all pilots.
struct Minima {
  uint32_t frame = 0;
  std::vector<uint32_t> per_block;
  bool operator==(const Minima&) const = default;
};
Message make_minima(const Minima& minima);
// The count must equal the grid's blocks; each minimum within 1..spp.
Minima parse_minima(const Message& m, const BlockGrid& grid, uint32_t spp);

// 212 SCENE: the scene the server is about to send, named by its id
// (scene_codec.h: SHA-256 of its messages unpacked). The client answers OK
// (send it) or 404 HAVE with the same id (it holds that scene: the server
// sends INIT next). An id is 64 lowercase hex digits, checked (501).
Message make_scene(std::string_view id);
std::string parse_scene(const Message& m);
Message make_have(std::string_view id);
std::string parse_have(const Message& m);

// 403 ALIVE: a client still at work on `frame` (keeps the server's timeout
// from taking it for dead during a long block).
Message make_alive(uint32_t frame);

Message make_done(uint32_t frame);
uint32_t parse_done(const Message& m);  // the frame number

// `code` must be 500..506. Bytes that are not printable ASCII become '?', and
// text beyond kMaxErrorText bytes is cut, so the line fits the default limit.
inline constexpr size_t kMaxErrorText = 1024;
Message make_error(Code code, std::string_view text);
Message make_error(const ProtocolError& error);
Message make_quit(std::string_view text = {});
// The free text of an OK, 5xx or QUIT line ("" if none).
std::string_view free_text(const Message& m);

}  // namespace dtracer::protocol
