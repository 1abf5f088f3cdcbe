// Fuzz targets for the code that reads peer and user input: the wire protocol
// parser, the scene decoder and the config parser. Each entry point feeds one
// input to the real code, catches only the documented input errors
// (InputError and its ProtocolError / PeerError), and checks invariants on
// what the code accepted. Anything else escaping, or a broken invariant, is a
// finding. The libFuzzer mains (tests/fuzz/*_fuzz.cpp) and the seeded smoke
// run in the gtest suite (tests/fuzz/fuzz_smoke_test.cpp) share these targets.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/protocol/protocol.h"

namespace dtracer {

// Input: one flags byte (parser limits and how the stream is cut into
// reads), then the byte stream.
int fuzz_protocol_stream(const uint8_t* data, size_t size);
// Input: config text, applied to a small scene that carries the names the
// shared configs use.
int fuzz_config(const uint8_t* data, size_t size);
// Input: one flags byte (decode limits), then records, see
// scene_decoder_input(); messages go to a SceneDecoder without the line
// grammar in the way.
int fuzz_scene_decoder(const uint8_t* data, size_t size);

// A broken invariant. By default a finding prints its text and aborts, which
// libFuzzer reports as a crash with a stack; the smoke test makes it throw
// this instead so that it can name the input.
class FuzzFinding : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};
void set_findings_throw(bool throw_findings);

// Known findings, by id, that are skipped so that a campaign can look past
// them (also read from DTRACER_FUZZ_IGNORE, comma-separated). Each has a
// DISABLED_ reproducer in fuzz_smoke_test.cpp until it is fixed.
void ignore_finding(std::string_view id);
bool finding_ignored(std::string_view id);

// Encoders for seed inputs.
std::string protocol_stream_input(uint8_t flags, std::string_view stream);
// Record: tag u8 (index into the scene codes 200..209, 211; 11 = INIT, i.e.
// finish(); 12 = a non-scene message), length u16 LE, for TEXTURE three u16
// LE arguments (index, W, H), then `length` payload bytes.
inline constexpr uint8_t kDecoderFinishTag = 11;
std::string scene_decoder_input(uint8_t flags, const std::vector<protocol::Message>& messages,
                                bool finish);

// The seed inputs the corpus under tests/fuzz/corpus/<target>/ is made of,
// as (file name, bytes); the config seeds are the shared scene configs.
struct Seed {
  std::string name;
  std::string bytes;
};
std::vector<Seed> protocol_stream_seeds();
std::vector<Seed> scene_decoder_seeds();

}  // namespace dtracer
