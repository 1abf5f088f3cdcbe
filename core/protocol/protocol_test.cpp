#include "core/protocol/protocol.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>

namespace dtracer::protocol {
namespace {

std::string bytes_of_floats(std::initializer_list<float> values) {
  PayloadWriter writer;
  for (float v : values) writer.f32(v);
  return writer.take();
}

// Arrays go on the wire as their words one by one would: little-endian,
// whatever the host, and they come back bit for bit (NaN payloads too).
TEST(Payload, ArraysAreTheirWordsInWireOrder) {
  const std::vector<float> floats = {1.0f, -0.0f, std::numeric_limits<float>::quiet_NaN(), 1e-45f};
  const std::vector<uint32_t> words = {0x01020304u, 0u, 0xffffffffu};
  PayloadWriter one_by_one, whole;
  for (float v : floats) one_by_one.f32(v);
  for (uint32_t v : words) one_by_one.u32(v);
  whole.f32s(floats);
  whole.u32s(words);
  const std::string bytes = whole.take();
  EXPECT_EQ(bytes, one_by_one.take());
  EXPECT_EQ(bytes.substr(16, 4), std::string("\x04\x03\x02\x01", 4));

  PayloadReader reader(bytes, "test");
  std::vector<float> floats_back(floats.size());
  std::vector<uint32_t> words_back(words.size());
  reader.f32s(floats_back);
  reader.u32s(words_back);
  for (size_t i = 0; i < floats.size(); ++i)
    EXPECT_EQ(std::bit_cast<uint32_t>(floats_back[i]), std::bit_cast<uint32_t>(floats[i]));
  EXPECT_EQ(words_back, words);
  EXPECT_EQ(reader.remaining(), 0u);
}

TEST(Payload, AnArrayPastTheEndIsRefused) {
  const std::string bytes(7, '\0');
  PayloadReader reader(bytes, "BLOCK 3");
  std::vector<uint32_t> two(2);
  try {
    reader.u32s(two);
    FAIL() << "read 8 bytes from 7";
  } catch (const ProtocolError& e) {
    EXPECT_NE(std::string(e.what()).find("BLOCK 3"), std::string::npos) << e.what();
  }
  EXPECT_EQ(reader.remaining(), 7u);
}

RenderJob sample_job() {
  RenderJob job;
  job.frame = 7;
  RenderParams& p = job.params;
  p.width = 640;
  p.height = 480;
  p.block_width = 32;
  p.block_height = 16;
  p.algorithm = Algorithm::kPathTracing;
  p.depth = 4;
  p.spp = 64;
  p.bounces = 6;
  p.confidence = 0.9999;
  p.time_limit = 1.0 / 3.0;
  p.range = 0.7f;
  p.stop_range = 1000.0f / 3.0f;
  p.seed = 18446744073709551615ull;
  p.target_error = 0.1 / 3.0;
  p.camera.position = {0.1f, -0.0f, 1e-45f};         // decimal-unfriendly, negative zero, denormal
  p.camera.target = {3.4e18f, -7.25f, 1.0f / 3.0f};  // far, but its rays stay finite in float
  p.camera.up = {0.0f, 0.0f, 1.0f};
  p.camera.vertical_fov_degrees = 39.597755f;
  return job;
}

BlockResult sample_block() {
  BlockResult block;
  block.frame = 7;
  block.block = 1;
  block.rgb = {0.5f, 1.0f, 2.0f, 0.0f, 1e-3f, 1e6f};  // a 1x2 block
  block.samples = {16, 17};
  block.variance = {0.25f, 1e-7f};
  return block;
}

// One message of every code, with free texts, optional tokens and payloads.
std::vector<Message> one_of_each() {
  std::vector<Message> messages = {
      make_ok(),
      make_ok("scene ok"),
      make_hello(),
      make_hello("s3cret-token"),
      make_init(sample_job().params),
      make_render(sample_job()),
      make_block(sample_block()),
      make_done(7),
      make_pilot({7, 3, 0.125}),
      make_minima({7, {4, 16, 64}}),
      make_quit(),
      make_quit("server shutting down"),
  };
  for (Code code : {Code::kVertices, Code::kVertexNormals, Code::kFaces, Code::kFaceNormals,
                    Code::kFaceMaterials, Code::kMaterials, Code::kLights, Code::kAreaLights,
                    Code::kTexCoords, Code::kFaceSmooth})
    messages.push_back(Message{code, {"raw", "12"}, bytes_of_floats({1.0f, 2.0f, 3.0f})});
  messages.push_back(Message{Code::kVertices, {"raw", "0"}, {}});  // an empty payload
  messages.push_back(Message{Code::kVertices, {"zstd", "480"}, "packed bytes"});
  messages.push_back(Message{
      Code::kTexture, {"0", "1", "1", "f32", "raw", "12"}, bytes_of_floats({0.25f, 0.5f, 0.75f})});
  messages.push_back(Message{Code::kTexture, {"0", "1", "1", "srgb8", "raw", "3"}, "\x01\x80\xff"});
  messages.push_back(make_scene(std::string(64, 'a')));
  messages.push_back(make_have(std::string(64, 'f')));
  for (Code code : {Code::kError, Code::kBadLine, Code::kBadPayload, Code::kBadSequence,
                    Code::kBadVersion, Code::kBadAuth, Code::kLimit})
    messages.push_back(make_error(code, "what  went wrong: \"x\""));
  messages.push_back(make_error(Code::kError, ""));
  // A payload holding every byte value, '\n' and '\r' included.
  std::string all_bytes;
  for (int b = 0; b < 256; ++b) all_bytes += static_cast<char>(b);
  messages.push_back(Message{Code::kFaceSmooth, {"raw", "256"}, all_bytes});
  return messages;
}

std::string wire(const std::vector<Message>& messages) {
  std::string bytes;
  for (const Message& m : messages) bytes += format(m);
  return bytes;
}

std::vector<Message> drain(MessageParser& parser) {
  std::vector<Message> out;
  while (std::optional<Message> m = parser.next()) out.push_back(std::move(*m));
  return out;
}

std::vector<Message> parse_split(std::string_view bytes, size_t split) {
  MessageParser parser;
  parser.feed(bytes.substr(0, split));
  std::vector<Message> out = drain(parser);
  parser.feed(bytes.substr(split));
  for (Message& m : drain(parser)) out.push_back(std::move(m));
  EXPECT_EQ(parser.buffered(), 0u);
  return out;
}

Message parse_one(std::string_view bytes, Limits limits = {}) {
  MessageParser parser(limits);
  parser.feed(bytes);
  std::optional<Message> m = parser.next();
  if (!m) throw std::logic_error("no complete message in test input");
  return *m;
}

// Runs `action`, which must throw ProtocolError with `reply` and a text that
// contains `needle`.
void expect_protocol_error(const std::function<void()>& action, Code reply,
                           std::string_view needle) {
  try {
    action();
    ADD_FAILURE() << "no ProtocolError, expected " << static_cast<int>(reply) << " naming \""
                  << needle << "\"";
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.reply(), reply) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "\"" << e.what() << "\" does not mention \"" << needle << "\"";
  }
}

void expect_line_error(std::string_view bytes, Code reply, std::string_view needle,
                       Limits limits = {}) {
  expect_protocol_error([&] { parse_one(bytes, limits); }, reply, needle);
}

// ---- Exact bytes and round trips ----

TEST(ProtocolFormat, WritesTheExactWireBytes) {
  EXPECT_EQ(format(make_ok()), "OK\n");
  EXPECT_EQ(format(make_ok("fine")), "OK fine\n");
  EXPECT_EQ(format(make_hello("tok")), "100 HELLO 3 tok\n");
  EXPECT_EQ(format(make_hello()), "100 HELLO 3\n");
  const std::string id = "b8ad047213b1882722055c2f7a7e98061bb9c61a19d80ef694af2c130495fd3f";
  EXPECT_EQ(format(make_scene(id)), "212 SCENE " + id + "\n");
  EXPECT_EQ(format(make_have(id)), "404 HAVE " + id + "\n");
  EXPECT_EQ(format(make_done(12)), "401 DONE 12\n");
  EXPECT_EQ(format(make_quit()), "600 QUIT\n");
  EXPECT_EQ(format(make_error(Code::kBadSequence, "no HELLO")), "503 BADSEQUENCE no HELLO\n");
  const std::string payload = bytes_of_floats({1.0f, 0.0f, -2.0f});
  EXPECT_EQ(format(Message{Code::kVertices, {"raw", "12"}, payload}),
            "200 VERTICES raw 12 12\n" + payload);
  EXPECT_EQ(payload.substr(0, 4), std::string("\x00\x00\x80\x3f", 4));  // 1.0f, little-endian
  EXPECT_EQ(format_header(Message{
                Code::kTexture, {"2", "4", "1", "f32", "zstd", "48"}, std::string(20, 'x')}),
            "209 TEXTURE 2 4 1 f32 zstd 48 20\n");
  RenderParams params;
  params.width = 100;
  params.height = 50;
  params.block_width = 16;
  params.block_height = 8;
  EXPECT_EQ(format(make_init(params)), "210 INIT 100 50 16 8\n");
}

TEST(ProtocolFormat, RenderLineUsesShortestFloats) {
  RenderJob job = sample_job();
  job.params.camera.position = {0.1f, 2.0f, -0.0f};
  job.params.camera.target = {0.0f, 0.0f, 0.0f};
  job.params.camera.vertical_fov_degrees = 45.0f;
  job.params.time_limit = 0.0;
  job.params.confidence = 0.9999;
  job.params.range = 1.0f;
  job.params.stop_range = 1024.0f;
  job.params.seed = 42;
  job.params.target_error = 0.0;
  EXPECT_EQ(format(make_render(job)),
            "300 RENDER 7 640 480 32 16 0.1 2 -0 0 0 0 0 0 1 45 pt 4 64 6 off 0.9999 0 1 1024 42 "
            "throughput 0\n");
}

TEST(ProtocolFormat, RefusesMessagesThatBreakTheGrammar) {
  EXPECT_THROW(format(Message{Code::kDone, {"1 2"}, {}}), std::invalid_argument);
  EXPECT_THROW(format(Message{Code::kDone, {}, {}}), std::invalid_argument);
  EXPECT_THROW(format(Message{Code::kDone, {"1"}, "payload"}), std::invalid_argument);
  EXPECT_THROW(format(Message{Code::kHello, {"1", ""}, {}}), std::invalid_argument);
  EXPECT_THROW(format(Message{Code::kError, {"line\nbreak"}, {}}), std::invalid_argument);
  EXPECT_THROW(format(Message{static_cast<Code>(999), {}, {}}), std::invalid_argument);
  EXPECT_THROW(make_error(Code::kOk, "x"), std::invalid_argument);
  EXPECT_THROW(make_block(BlockResult{1, 0, {1.0f}, {1}, {0.0f}}), std::invalid_argument);
  EXPECT_THROW(make_block(BlockResult{1, 0, {1.0f, 1.0f, 1.0f}, {1}, {}}), std::invalid_argument);
}

// A block whose pixels all have the same count sends it once, in the line,
// and no variances when that count is one: what a fixed frame's blocks are.
TEST(ProtocolRoundTrip, BlocksOfUniformCountsLeaveOutWhatTheyDoNotNeed) {
  const BlockGrid grid(3, 2, 2, 2);  // block 1 is the clipped 1x2 column
  BlockResult one = sample_block();
  one.samples = {1, 1};
  one.variance = {0.0f, 0.0f};
  Message m = make_block(one);
  EXPECT_EQ(m.args[2], "1");
  EXPECT_EQ(m.payload.size(), 12u * 2);
  EXPECT_EQ(parse_block(parse_one(format(m)), grid), one);

  BlockResult four = sample_block();
  four.samples = {4, 4};
  m = make_block(four);
  EXPECT_EQ(m.args[2], "4");
  EXPECT_EQ(m.payload.size(), 16u * 2);
  EXPECT_EQ(parse_block(parse_one(format(m)), grid), four);

  m = make_block(sample_block());  // 16 and 17 samples: the counts travel
  EXPECT_EQ(m.args[2], "0");
  EXPECT_EQ(m.payload.size(), 20u * 2);

  one.variance[1] = 0.5f;  // an estimate from one sample: the caller's bug
  EXPECT_THROW(make_block(one), std::invalid_argument);
}

TEST(ProtocolRoundTrip, EveryMessageTypeParsesBackEqual) {
  for (const Message& m : one_of_each()) {
    SCOPED_TRACE(format_header(m));
    EXPECT_EQ(parse_one(format(m)), m);
  }
}

TEST(ProtocolRoundTrip, TypedMessages) {
  const Hello hello = parse_hello(parse_one(format(make_hello("tok", 9))));
  EXPECT_EQ(hello.version, 9);
  EXPECT_EQ(hello.token, "tok");
  EXPECT_EQ(parse_hello(parse_one(format(make_hello()))).token, "");

  const InitInfo init = parse_init(parse_one(format(make_init(sample_job().params))));
  EXPECT_EQ(init, (InitInfo{640, 480, 32, 16}));
  EXPECT_EQ(init.grid().block_count(), 20u * 30u);

  const BlockResult block = sample_block();
  const BlockGrid grid(3, 2, 2, 2);  // block 1 is the clipped 1x2 column
  EXPECT_EQ(parse_block(parse_one(format(make_block(block))), grid), block);
  EXPECT_EQ(parse_done(parse_one(format(make_done(4000000000u)))), 4000000000u);

  const Message error = parse_one(format(make_error(Code::kLimit, "too big")));
  EXPECT_EQ(error.code, Code::kLimit);
  EXPECT_EQ(free_text(error), "too big");
  EXPECT_EQ(free_text(parse_one("OK\n")), "");
  EXPECT_NO_THROW(expect_ok(parse_one("OK whatever follows\n")));
}

void expect_same_bits(float a, float b) {
  EXPECT_EQ(std::bit_cast<uint32_t>(a), std::bit_cast<uint32_t>(b)) << a;
}

void expect_same_bits(const glm::vec3& a, const glm::vec3& b) {
  for (int i = 0; i < 3; ++i) expect_same_bits(a[i], b[i]);
}

void expect_same_job(const RenderJob& a, const RenderJob& b) {
  EXPECT_EQ(a.frame, b.frame);
  const RenderParams &p = a.params, &q = b.params;
  EXPECT_EQ(p.width, q.width);
  EXPECT_EQ(p.height, q.height);
  EXPECT_EQ(p.block_width, q.block_width);
  EXPECT_EQ(p.block_height, q.block_height);
  EXPECT_EQ(p.algorithm, q.algorithm);
  EXPECT_EQ(p.depth, q.depth);
  EXPECT_EQ(p.spp, q.spp);
  EXPECT_EQ(p.bounces, q.bounces);
  EXPECT_EQ(p.pilot, q.pilot);
  EXPECT_EQ(std::bit_cast<uint64_t>(p.confidence), std::bit_cast<uint64_t>(q.confidence));
  EXPECT_EQ(std::bit_cast<uint64_t>(p.time_limit), std::bit_cast<uint64_t>(q.time_limit));
  expect_same_bits(p.range, q.range);
  expect_same_bits(p.stop_range, q.stop_range);
  EXPECT_EQ(p.seed, q.seed);
  expect_same_bits(p.camera.position, q.camera.position);
  expect_same_bits(p.camera.target, q.camera.target);
  expect_same_bits(p.camera.up, q.camera.up);
  expect_same_bits(p.camera.vertical_fov_degrees, q.camera.vertical_fov_degrees);
}

TEST(ProtocolRoundTrip, RenderFloatsAreBitExact) {
  expect_same_job(parse_render(parse_one(format(make_render(sample_job())))), sample_job());
  RenderJob rt = sample_job();
  rt.params.algorithm = Algorithm::kRayTracing;
  expect_same_job(parse_render(parse_one(format(make_render(rt)))), rt);
}

// An up vector whose camera basis stays finite in float (RENDER refuses others).
bool usable_in_float(const glm::vec3& up) {
  const glm::vec3 right = glm::normalize(glm::cross(glm::vec3(0, 1, 0), up));
  return std::isfinite(right.x) && std::isfinite(right.y) && std::isfinite(right.z);
}

TEST(ProtocolRoundTrip, RandomFloatBitPatternsSurviveRender) {
  std::mt19937 rng(1234);
  for (int i = 0; i < 2000; ++i) {
    RenderJob job = sample_job();
    // Any finite up that is not along the view direction (+y here) is valid.
    job.params.camera.position = {0.0f, 0.0f, 0.0f};
    job.params.camera.target = {0.0f, 1.0f, 0.0f};
    float x, z;
    do {
      x = std::bit_cast<float>(static_cast<uint32_t>(rng()));
      z = std::bit_cast<float>(static_cast<uint32_t>(rng()));
    } while (!std::isfinite(x) || !std::isfinite(z) || (x == 0 && z == 0) ||
             !usable_in_float(glm::vec3(x, 0.0f, z)));
    job.params.camera.up = {x, 0.0f, z};
    job.params.confidence = std::uniform_real_distribution<double>(1e-300, 1.0)(rng);
    job.params.time_limit =
        std::bit_cast<double>((uint64_t{rng()} << 32 | rng()) & 0x7fefffffffffffffull);
    do {  // any positive finite float, denormals included
      job.params.stop_range = std::bit_cast<float>(static_cast<uint32_t>(rng()) & 0x7fffffffu);
    } while (!(job.params.stop_range > 0.0f) || !std::isfinite(job.params.stop_range));
    expect_same_job(parse_render(parse_one(format(make_render(job)))), job);
  }
}

// ---- Any byte split ----

TEST(ProtocolParser, EveryMessageSplitAtEveryByteParsesTheSame) {
  for (const Message& m : one_of_each()) {
    const std::string bytes = format(m);
    SCOPED_TRACE(format_header(m));
    for (size_t split = 0; split <= bytes.size(); ++split) {
      const std::vector<Message> parsed = parse_split(bytes, split);
      ASSERT_EQ(parsed.size(), 1u) << "split at " << split;
      ASSERT_EQ(parsed[0], m) << "split at " << split;
    }
  }
}

TEST(ProtocolParser, WholeStreamSplitAtEveryByteParsesTheSame) {
  const std::vector<Message> messages = one_of_each();
  const std::string bytes = wire(messages);
  for (size_t split = 0; split <= bytes.size(); ++split)
    ASSERT_EQ(parse_split(bytes, split), messages) << split;
}

TEST(ProtocolParser, ByteByByteAndAllAtOnce) {
  const std::vector<Message> messages = one_of_each();
  const std::string bytes = wire(messages);
  MessageParser byte_parser;
  std::vector<Message> byte_by_byte;
  for (char c : bytes) {
    byte_parser.feed(std::string_view(&c, 1));
    for (Message& m : drain(byte_parser)) byte_by_byte.push_back(std::move(m));
  }
  EXPECT_EQ(byte_by_byte, messages);

  MessageParser at_once;
  at_once.feed(bytes);
  EXPECT_EQ(at_once.buffered(), bytes.size());  // all queued, none taken yet
  EXPECT_EQ(drain(at_once), messages);
  EXPECT_EQ(at_once.buffered(), 0u);
}

TEST(ProtocolParser, AcceptsCrLf) {
  const Message m = parse_one("401 DONE 3\r\n");
  EXPECT_EQ(m, make_done(3));
  const std::string payload = bytes_of_floats({1, 2, 3});
  EXPECT_EQ(parse_one("200 VERTICES raw 12 12\r\n" + payload),
            (Message{Code::kVertices, {"raw", "12"}, payload}));
  EXPECT_EQ(parse_one("OK\r\n"), make_ok());
}

TEST(ProtocolParser, TruncatedPayloadWaitsForTheRest) {
  const std::string payload = bytes_of_floats({1, 2, 3});
  const std::string bytes = "200 VERTICES raw 12 12\n" + payload;
  MessageParser parser;
  parser.feed(bytes.substr(0, 23 + 5));
  EXPECT_EQ(parser.next(), std::nullopt);
  EXPECT_EQ(parser.buffered(), 28u);
  parser.feed(bytes.substr(28));
  EXPECT_EQ(parser.next(), (Message{Code::kVertices, {"raw", "12"}, payload}));
  EXPECT_EQ(parser.buffered(), 0u);
}

TEST(ProtocolParser, LineOfExactlyMaxLengthIsAccepted) {
  const Limits limits{.max_line = 16};
  const std::string line = "OK " + std::string(13, 'x');  // 16 bytes
  EXPECT_EQ(parse_one(line + "\n", limits).args.at(0), std::string(13, 'x'));
  EXPECT_EQ(parse_one(line + "\r\n", limits).args.at(0), std::string(13, 'x'));
  expect_line_error(line + "x\n", Code::kLimit, "limit of 16", limits);
}

// ---- Errors ----

TEST(ProtocolErrors, OverlongLineIsRejectedWithoutBufferingIt) {
  const Limits limits{.max_line = 64};
  MessageParser parser(limits);
  parser.feed(std::string(64, 'A'));
  EXPECT_EQ(parser.next(), std::nullopt);  // might still end here
  EXPECT_EQ(parser.buffered(), 64u);
  parser.feed("A");
  expect_protocol_error([&] { parser.next(); }, Code::kLimit, "line longer than the limit of 64");
  // The connection is dead: more input is dropped, not buffered.
  for (int i = 0; i < 1000; ++i) parser.feed(std::string(1000, 'A'));
  EXPECT_EQ(parser.buffered(), 0u);
  expect_protocol_error([&] { parser.next(); }, Code::kLimit, "limit");
}

TEST(ProtocolErrors, OverlongLineInOneBigFeed) {
  MessageParser parser;  // default 4096
  parser.feed(std::string(10'000'000, 'A'));
  EXPECT_EQ(parser.buffered(), 0u);
  expect_protocol_error([&] { parser.next(); }, Code::kLimit, "limit of 4096");
}

TEST(ProtocolErrors, BadPayloadLength) {
  expect_line_error("200 VERTICES raw 12 -12\n", Code::kBadLine, "negative payload length");
  expect_line_error("200 VERTICES raw 1 99999999999999999999999999\n", Code::kLimit,
                    "exceeds the limit");
  expect_line_error("200 VERTICES raw 12 12abc\n", Code::kBadLine, "not a decimal number");
  expect_line_error("200 VERTICES raw 12 +12\n", Code::kBadLine, "not a decimal number");
  expect_line_error("200 VERTICES raw 12\n", Code::kBadLine, "missing <LGT>");
  expect_line_error("209 TEXTURE 0 1 1 f32 raw 12\n", Code::kBadLine, "missing <LGT>");
  expect_line_error("400 BLOCK 1 2 3 4 16\n", Code::kBadLine, "wrong argument count");
  expect_line_error("200 VERTICES raw 101 101\n", Code::kLimit, "exceeds the limit of 100 bytes",
                    Limits{.max_payload = 100});
}

TEST(ProtocolParser, PayloadAtTheLimitIsAcceptedAndHeldAsItArrives) {
  MessageParser parser(Limits{.max_payload = 1000});
  parser.feed("200 VERTICES raw 1000 1000\n");
  EXPECT_EQ(parser.buffered(), 27u);  // the line only
  parser.feed("xyz");
  EXPECT_EQ(parser.buffered(), 30u);
}

TEST(ProtocolErrors, BadCodesAndWords) {
  expect_line_error("999 FOO\n", Code::kBadLine, "unknown code 999");
  expect_line_error("000 OK\n", Code::kBadLine, "unknown code 000");
  expect_line_error("200 FACES raw 0 0\n", Code::kBadLine, "code 200 is VERTICES, not \"FACES\"");
  expect_line_error("200 vertices raw 0 0\n", Code::kBadLine, "code 200 is VERTICES");
  expect_line_error("401\n", Code::kBadLine, "code 401 is DONE");
  expect_line_error("GET / HTTP/1.1\r\n", Code::kBadLine, "expected a 3-digit code or OK");
  expect_line_error("OKAY\n", Code::kBadLine, "expected a 3-digit code or OK");
  expect_line_error("\n", Code::kBadLine, "empty line");
  expect_line_error("\r\n", Code::kBadLine, "empty line");
}

TEST(ProtocolErrors, BadTokens) {
  expect_line_error("401 DONE\n", Code::kBadLine, "wrong argument count 0");
  expect_line_error("401 DONE 1 2\n", Code::kBadLine, "wrong argument count 2");
  expect_line_error("401 DONE  1\n", Code::kBadLine, "single spaces");
  expect_line_error("401 DONE 1 \n", Code::kBadLine, "single spaces");
  expect_line_error("401 DONE 1\x01\n", Code::kBadLine, "byte 0x01 at column 11 is not printable");
  expect_line_error("401 DONE 1\r\r\n", Code::kBadLine, "0x0D");
  expect_line_error("401 DONE \xc3\xa9\n", Code::kBadLine, "0xC3");
  expect_line_error("100 HELLO\n", Code::kBadLine, "wrong argument count");
  expect_line_error("100 HELLO 3 a b\n", Code::kBadLine, "wrong argument count");
}

TEST(ProtocolErrors, ErrorNamesTheByteOffsetAndIsSticky) {
  MessageParser parser;
  parser.feed("OK\n401 DONE 1\n999 X\nOK\n");
  EXPECT_EQ(parser.next(), make_ok());
  EXPECT_EQ(parser.next(), make_done(1));
  expect_protocol_error([&] { parser.next(); }, Code::kBadLine, "byte 14: unknown code 999");
  expect_protocol_error([&] { parser.next(); }, Code::kBadLine, "byte 14");
}

TEST(ProtocolErrors, RandomBytesAreRejected) {
  std::mt19937 rng(20240601);
  for (int trial = 0; trial < 200; ++trial) {
    std::string bytes(5000, '\0');
    for (char& c : bytes) c = static_cast<char>(rng());
    MessageParser parser;
    parser.feed(bytes);
    try {
      drain(parser);
      ADD_FAILURE() << "trial " << trial << " parsed";
    } catch (const ProtocolError& e) {
      EXPECT_TRUE(e.reply() == Code::kBadLine || e.reply() == Code::kLimit) << e.what();
      EXPECT_NE(std::string(e.what()).find("byte 0:"), std::string::npos) << e.what();
    }
  }
}

TEST(ProtocolErrors, NonNumericArguments) {
  expect_protocol_error([] { parse_done(parse_one("401 DONE x\n")); }, Code::kBadLine,
                        "DONE frame: \"x\"");
  expect_protocol_error([] { parse_done(parse_one("401 DONE -1\n")); }, Code::kBadLine, "unsigned");
  expect_protocol_error([] { parse_done(parse_one("401 DONE 4294967296\n")); }, Code::kBadLine,
                        "DONE frame");
  expect_protocol_error([] { parse_hello(parse_one("100 HELLO one\n")); }, Code::kBadLine,
                        "HELLO version");
  expect_protocol_error([] { parse_init(parse_one("210 INIT 1 2 3 x\n")); }, Code::kBadLine,
                        "INIT BH");
  expect_protocol_error([] { parse_init(parse_one("210 INIT 0 2 3 4\n")); }, Code::kBadLine,
                        "INIT W: must be");
  expect_protocol_error([] { parse_init(parse_one("210 INIT 1 40000 3 4\n")); }, Code::kLimit,
                        "INIT H: 40000 exceeds");
}

// RENDER with argument `index` replaced by `value` must fail naming `needle`.
void expect_render_error(size_t index, std::string value, Code reply, std::string_view needle) {
  Message m = make_render(sample_job());
  m.args.at(index) = std::move(value);
  SCOPED_TRACE(format_header(m));
  expect_protocol_error([&] { parse_render(parse_one(format(m))); }, reply, needle);
}

TEST(Protocol, RenderTakesItsLimits) {
  RenderJob job = sample_job();
  job.params.depth = kMaxDepth;
  job.params.spp = kMaxSpp;
  job.params.bounces = kMaxBounces;
  job.params.block_width = job.params.block_height = 4096;  // kMaxBlockPixels
  const RenderJob back = parse_render(parse_one(format(make_render(job))));
  EXPECT_EQ(back.params.depth, kMaxDepth);
  EXPECT_EQ(back.params.spp, kMaxSpp);
  EXPECT_EQ(back.params.bounces, kMaxBounces);
  EXPECT_EQ(back.params.block_width, 4096u);
}

// A client holds a block's per-pixel state: one block of 32768 x 32768 was a bad_alloc.
TEST(ProtocolErrors, BlocksOfTooManyPixels) {
  for (const bool init : {true, false}) {
    RenderJob job = sample_job();
    job.params.block_width = 4097;
    job.params.block_height = 4096;
    const Message m = init ? make_init(job.params) : make_render(job);
    SCOPED_TRACE(format_header(m));
    expect_protocol_error(
        [&] {
          const Message parsed = parse_one(format(m));
          init ? (void)parse_init(parsed) : (void)parse_render(parsed);
        },
        Code::kLimit, "BW x BH: 16781312 pixels exceed the limit of 16777216");
  }
}

TEST(ProtocolErrors, BadRenderValues) {
  expect_render_error(0, "x", Code::kBadLine, "RENDER frame");
  expect_render_error(1, "0", Code::kBadLine, "RENDER W");
  expect_render_error(4, "99999", Code::kLimit, "RENDER BH: 99999 exceeds");
  expect_render_error(5, "nan", Code::kBadLine, "RENDER px: \"nan\" is not a finite number");
  expect_render_error(7, "inf", Code::kBadLine, "RENDER pz");
  expect_render_error(9, "1e39", Code::kBadLine, "RENDER ty");  // beyond float
  expect_render_error(11, "0x1p3", Code::kBadLine, "RENDER ux");
  expect_render_error(14, "180", Code::kBadLine, "RENDER fov: 180 is not in (0, 180)");
  expect_render_error(14, "0", Code::kBadLine, "RENDER fov");
  expect_render_error(15, "mlt", Code::kBadLine, "RENDER algorithm: \"mlt\" is neither rt nor pt");
  expect_render_error(16, "-1", Code::kBadLine, "RENDER depth");
  // A client would hold D + 2 packets of rays: 4294967295 was a bad_alloc.
  expect_render_error(16, "4294967295", Code::kLimit,
                      "RENDER depth: 4294967295 exceeds the limit of 64");
  expect_render_error(16, "65", Code::kLimit, "RENDER depth: 65 exceeds the limit of 64");
  expect_render_error(17, "0", Code::kBadLine, "RENDER spp: must be at least 1");
  expect_render_error(17, "1048577", Code::kLimit,
                      "RENDER spp: 1048577 exceeds the limit of 1048576");
  expect_render_error(18, "1.5", Code::kBadLine, "RENDER bounces");
  expect_render_error(18, "1025", Code::kLimit, "RENDER bounces: 1025 exceeds the limit of 1024");
  expect_render_error(19, "on", Code::kBadLine, "RENDER psm");
  expect_render_error(20, "1", Code::kBadLine, "RENDER ci: 1 is not in (0, 1)");
  expect_render_error(21, "-1", Code::kBadLine, "RENDER time-limit: -1 is negative");
  expect_render_error(22, "0", Code::kBadLine, "RENDER range: 0 is not positive");
  expect_render_error(23, "nan", Code::kBadLine,
                      "RENDER stop-range: \"nan\" is not a finite number");
  expect_render_error(23, "inf", Code::kBadLine, "RENDER stop-range: \"inf\" is not a finite");
  expect_render_error(23, "1e39", Code::kBadLine, "RENDER stop-range");  // beyond float
  expect_render_error(23, "-1024", Code::kBadLine, "RENDER stop-range: -1024 is not positive");
  expect_render_error(23, "0", Code::kBadLine, "RENDER stop-range: 0 is not positive");
  expect_render_error(23, "-0", Code::kBadLine, "RENDER stop-range: -0 is not positive");
  expect_render_error(23, "x", Code::kBadLine, "RENDER stop-range: \"x\" is not a finite number");
  expect_render_error(24, "18446744073709551616", Code::kBadLine, "RENDER seed");
  expect_render_error(25, "always", Code::kBadLine,
                      "RENDER roulette: \"always\" is not a roulette (throughput or thesis)");
  expect_render_error(26, "-0.01", Code::kBadLine, "RENDER target-error: -0.01 is negative");
  expect_render_error(26, "nan", Code::kBadLine,
                      "RENDER target-error: \"nan\" is not a finite number");
}

TEST(ProtocolRoundTrip, EveryRoulette) {
  for (const auto& [name, roulette] : kRouletteNames) {
    RenderJob job = sample_job();
    job.params.roulette = roulette;
    EXPECT_EQ(parse_render(parse_one(format(make_render(job)))).params.roulette, roulette) << name;
  }
}

TEST(ProtocolRoundTrip, EveryPilotMethodAndThePilotExchange) {
  for (const auto& [name, method] : kPilotMethodNames) {
    RenderJob job = sample_job();
    job.params.pilot = method;
    job.params.range = 0.25f;
    job.params.stop_range = 4096.0f;  // the stop's own range, apart from the display's
    const RenderJob back = parse_render(parse_one(format(make_render(job))));
    EXPECT_EQ(back.params.pilot, method) << name;
    EXPECT_EQ(back.params.range, 0.25f);
    EXPECT_EQ(back.params.stop_range, 4096.0f);
  }
  const BlockGrid grid(64, 32, 16, 16);  // 8 blocks
  EXPECT_EQ(parse_pilot(make_pilot({2, 7, 0.5}), grid), (PilotResult{2, 7, 0.5}));
  expect_protocol_error(
      [&] {
        parse_pilot(make_pilot({2, 8, 0.5}), grid);
      },
      Code::kBadLine, "PILOT block-index: 8 is not below the block count 8");
  expect_protocol_error(
      [&] {
        parse_pilot(make_pilot({2, 1, -1.0}), grid);
      },
      Code::kBadLine, "PILOT metric: -1 is negative");
  const Minima minima{2, {1, 2, 3, 4, 5, 6, 7, 8}};
  EXPECT_EQ(parse_minima(make_minima(minima), grid, 8), minima);
  expect_protocol_error([&] { parse_minima(make_minima(minima), grid, 7); }, Code::kBadPayload,
                        "block 7 minimum 8 is not within 1..7");
  expect_protocol_error(
      [&] {
        parse_minima(make_minima({2, {1, 2}}), grid, 8);
      },
      Code::kBadPayload, "expected 32");
}

TEST(ProtocolRoundTrip, AssignAndCancelNameBlocksInIncreasingOrder) {
  const BlockGrid grid(64, 32, 16, 16);  // 8 blocks
  const BlockList list{4, {0, 3, 7}};
  EXPECT_EQ(format_header(make_assign(list)), "302 ASSIGN 4 12\n");
  EXPECT_EQ(format_header(make_cancel(list)), "303 CANCEL 4 12\n");
  EXPECT_EQ(parse_assign(parse_one(format(make_assign(list))), grid), list);
  EXPECT_EQ(parse_cancel(parse_one(format(make_cancel(list))), grid), list);
  EXPECT_EQ(frame_number(make_assign(list)), 4u);
  EXPECT_EQ(sender(Code::kAssign), Sender::kServer);
  EXPECT_TRUE(has_payload(Code::kCancel));
  expect_protocol_error(
      [&] {
        parse_assign(make_assign({4, {}}), grid);
      },
      Code::kBadPayload, "ASSIGN: payload length 0 is not a positive multiple of 4");
  expect_protocol_error(
      [&] {
        parse_assign(Message{Code::kAssign, {"4"}, "abc"}, grid);
      },
      Code::kBadPayload, "payload length 3");
  expect_protocol_error(
      [&] {
        parse_assign(make_assign({4, {2, 8}}), grid);
      },
      Code::kBadPayload, "ASSIGN: block 8 is not below the block count 8");
  expect_protocol_error(
      [&] {
        parse_cancel(make_cancel({4, {3, 3}}), grid);
      },
      Code::kBadPayload, "CANCEL: block 3 after block 3 (blocks go in increasing order)");
  expect_protocol_error(
      [&] {
        parse_assign(make_assign({4, {5, 1}}), grid);
      },
      Code::kBadPayload, "block 1 after block 5");
  expect_protocol_error(
      [&] {
        parse_assign(Message{Code::kAssign, {"x"}, "abcd"}, grid);
      },
      Code::kBadLine, "ASSIGN frame");
  expect_protocol_error(
      [] {
        frame_number(Message{Code::kDone, {"-1"}, {}});
      },
      Code::kBadLine, "DONE frame");
}

TEST(ProtocolErrors, DegenerateCameras) {
  RenderJob job = sample_job();
  job.params.camera.target = job.params.camera.position;
  expect_protocol_error([&] { parse_render(make_render(job)); }, Code::kBadLine,
                        "target equals position");
  job = sample_job();
  job.params.camera.up = {0, 0, 0};
  expect_protocol_error([&] { parse_render(make_render(job)); }, Code::kBadLine,
                        "up is the zero vector");
  job = sample_job();
  job.params.camera.position = {0, 0, 0};
  job.params.camera.target = {0, 0, -5};
  expect_protocol_error([&] { parse_render(make_render(job)); }, Code::kBadLine, "up is parallel");
}

TEST(ProtocolErrors, BadBlocks) {
  const BlockGrid grid(3, 2, 2, 2);  // blocks: 0 is 2x2, 1 is 1x2
  Message m = make_block(sample_block());
  m.args[1] = "2";
  expect_protocol_error([&] { parse_block(m, grid); }, Code::kBadLine,
                        "block-index: 2 is not below the block count 2");
  m.args[1] = "0";  // the 2x2 block wants 80 bytes, this carries 40
  expect_protocol_error([&] { parse_block(m, grid); }, Code::kBadPayload,
                        "payload length 40, expected 80 for a 2x2");
  m = make_block(sample_block());
  m.payload.resize(32);  // no variances
  expect_protocol_error([&] { parse_block(m, grid); }, Code::kBadPayload,
                        "payload length 32, expected 40 for a 1x2 block of spp 0 (20 bytes per "
                        "pixel)");
  m = make_block(sample_block());
  m.args[2] = "1";  // said to be one sample a pixel, but carries the counts and variances
  expect_protocol_error([&] { parse_block(m, grid); }, Code::kBadPayload,
                        "expected 24 for a 1x2 block of spp 1 (12 bytes per pixel)");
  m.args[2] = "-1";
  expect_protocol_error([&] { parse_block(m, grid); }, Code::kBadLine, "BLOCK spp");
  BlockResult bad = sample_block();
  bad.rgb[4] = std::numeric_limits<float>::quiet_NaN();
  expect_protocol_error([&] { parse_block(make_block(bad), grid); }, Code::kBadPayload,
                        "radiance nan of pixel 1 channel 1");
  bad = sample_block();
  bad.rgb[0] = -1.0f;
  expect_protocol_error([&] { parse_block(make_block(bad), grid); }, Code::kBadPayload,
                        "radiance -1 of pixel 0");
  bad = sample_block();
  bad.rgb[2] = std::numeric_limits<float>::infinity();
  expect_protocol_error([&] { parse_block(make_block(bad), grid); }, Code::kBadPayload,
                        "not finite");
  bad = sample_block();
  bad.variance[1] = std::numeric_limits<float>::quiet_NaN();
  expect_protocol_error([&] { parse_block(make_block(bad), grid); }, Code::kBadPayload,
                        "BLOCK 1: variance nan of pixel 1 is not finite and >= 0");
  bad = sample_block();
  bad.variance[0] = -0.5f;
  expect_protocol_error([&] { parse_block(make_block(bad), grid); }, Code::kBadPayload,
                        "variance -0.5 of pixel 0 is not finite and >= 0");
  bad = sample_block();
  bad.variance[0] = std::numeric_limits<float>::infinity();
  expect_protocol_error([&] { parse_block(make_block(bad), grid); }, Code::kBadPayload,
                        "variance inf of pixel 0");
  bad = sample_block();
  bad.samples[1] = 1;  // one sample has no spread to estimate from
  expect_protocol_error([&] { parse_block(make_block(bad), grid); }, Code::kBadPayload,
                        "variance 1e-07 of pixel 1 from 1 sample(s): an estimate needs two");
  bad.variance[1] = 0.0f;
  EXPECT_EQ(parse_block(make_block(bad), grid), bad);
}

// The radiance check runs over runs of values: a bad value is found in any
// run and at any place in it, the first one is named, and the edges of the
// valid range (-0, FLT_MAX) pass while the smallest negative float does not.
TEST(ProtocolErrors, BadRadianceAnywhereInALargeBlock) {
  const BlockGrid grid(16, 16, 16, 16);  // one block of 256 pixels, 768 values
  BlockResult good;
  good.frame = 1;
  good.rgb.assign(768, 0.25f);
  good.rgb[5] = -0.0f;
  good.rgb[6] = std::numeric_limits<float>::max();
  good.samples.assign(256, 1);
  good.variance.assign(256, 0.0f);
  EXPECT_EQ(parse_block(make_block(good), grid), good);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const float tiny_negative = -std::numeric_limits<float>::denorm_min();
  for (const size_t at : {size_t{63}, size_t{64}, size_t{700}, size_t{767}}) {
    for (const float value : {nan, inf, -inf, tiny_negative}) {
      BlockResult bad = good;
      bad.rgb[at] = value;
      if (at + 1 < bad.rgb.size()) bad.rgb[at + 1] = nan;  // a later bad value is not the one named
      const Message m = make_block(bad);
      expect_protocol_error([&] { parse_block(m, grid); }, Code::kBadPayload,
                            "of pixel " + std::to_string(at / 3) + " channel " +
                                std::to_string(at % 3) + " is not finite");
    }
  }
}

TEST(ProtocolErrors, SceneIds) {
  const std::string id(64, '0');
  EXPECT_EQ(parse_scene(make_scene(id)), id);
  EXPECT_EQ(parse_have(make_have(id)), id);
  expect_protocol_error([] { parse_scene(make_scene("abc")); }, Code::kBadLine,
                        "SCENE id: \"abc\" is not 64 lowercase hex digits");
  expect_protocol_error([] { parse_have(make_have(std::string(64, 'A'))); }, Code::kBadLine,
                        "HAVE id");
  expect_protocol_error([&] { parse_have(make_scene(id)); }, Code::kBadSequence, "expected HAVE");
}

TEST(ProtocolErrors, UnexpectedMessages) {
  expect_protocol_error([] { parse_render(make_done(1)); }, Code::kBadSequence,
                        "expected RENDER, got 401 DONE");
  expect_protocol_error([] { expect_ok(make_hello()); }, Code::kBadSequence,
                        "expected OK, got 100 HELLO");
  try {
    expect_ok(make_error(Code::kBadAuth, "wrong token"));
    ADD_FAILURE() << "no PeerError";
  } catch (const PeerError& e) {
    EXPECT_EQ(e.code(), Code::kBadAuth);
    EXPECT_STREQ(e.what(), "peer sent 505 AUTH: wrong token");
  }
}

TEST(ProtocolErrors, ErrorTextIsMadeSafeToSend) {
  const Message m = make_error(Code::kError, "line\nbreak\x01" + std::string(5000, 'x'));
  ASSERT_EQ(m.args.size(), 1u);
  EXPECT_EQ(m.args[0].substr(0, 12), "line?break?x");
  EXPECT_EQ(m.args[0].size(), kMaxErrorText);
  EXPECT_EQ(parse_one(format(m)), m);  // fits the default line limit
  const ProtocolError error(Code::kBadPayload, "FACES: bad");
  EXPECT_EQ(format(make_error(error)), "502 BADPAYLOAD FACES: bad\n");
}

TEST(ProtocolCodes, TableIsConsistent) {
  EXPECT_EQ(word(Code::kFaceSmooth), "FACESMOOTH");
  EXPECT_EQ(word(Code::kOk), "OK");
  EXPECT_EQ(word(static_cast<Code>(299)), "");
  EXPECT_EQ(code_from_number(211), Code::kFaceSmooth);
  EXPECT_EQ(code_from_number(0), std::nullopt);
  EXPECT_EQ(code_from_number(212), Code::kScene);
  EXPECT_EQ(code_from_number(213), std::nullopt);
  EXPECT_EQ(code_from_number(404), Code::kHave);
  EXPECT_EQ(sender(Code::kScene), Sender::kServer);
  EXPECT_EQ(sender(Code::kHave), Sender::kClient);
  EXPECT_EQ(sender(Code::kHello), Sender::kClient);
  EXPECT_EQ(sender(Code::kRender), Sender::kServer);
  EXPECT_EQ(sender(Code::kBadLine), Sender::kEither);
  EXPECT_TRUE(has_payload(Code::kBlock));
  EXPECT_FALSE(has_payload(Code::kDone));
  EXPECT_TRUE(is_error(Code::kLimit));
  EXPECT_FALSE(is_error(Code::kQuit));
  EXPECT_TRUE(has_free_text(Code::kQuit));
}

}  // namespace
}  // namespace dtracer::protocol
