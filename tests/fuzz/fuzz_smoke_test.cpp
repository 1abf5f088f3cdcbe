// A short, deterministic run of the fuzz targets (tests/fuzz/fuzz_targets.h)
// inside the normal suite: every seed of tests/fuzz/corpus/<target>/, then
// 20k mutations of them from a fixed-seed pcg32 (bit flips, truncations,
// splices, length-field edits, inserts, erases). It catches regressions
// that the libFuzzer campaigns (docs/fuzzing.md) found or would find, with
// gcc and without sanitizers.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <pcg_random.hpp>
#include <sstream>

#include "core/protocol/scene_codec.h"
#include "core/render/area_lights.h"
#include "core/render/trace_scene.h"
#include "core/scene/camera_ray.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

namespace fs = std::filesystem;

constexpr int kMutations = 20000;

fs::path corpus_dir(const std::string& target) {
  return fs::path(DTRACER_SOURCE_DIR) / "tests/fuzz/corpus" / target;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// Sorted by name, so that the run does not depend on directory order.
std::vector<std::string> read_corpus(const std::string& target) {
  std::vector<fs::path> paths;
  for (const auto& entry : fs::directory_iterator(corpus_dir(target)))
    if (entry.is_regular_file()) paths.push_back(entry.path());
  std::sort(paths.begin(), paths.end());
  std::vector<std::string> seeds;
  for (const fs::path& path : paths) seeds.push_back(read_file(path));
  return seeds;
}

// Decimal texts that sit on a limit or just past one, and near-numbers.
const std::vector<std::string> kNumbers = {"0",
                                           "1",
                                           "-1",
                                           "2",
                                           "4096",
                                           "4097",
                                           "65535",
                                           "65536",
                                           "16384",
                                           "16385",
                                           "32768",
                                           "32769",
                                           "4294967295",
                                           "4294967296",
                                           "1073741824",
                                           "1073741825",
                                           "-0",
                                           "+1",
                                           "1e3",
                                           "0x10",
                                           "abc",
                                           "",
                                           "nan",
                                           "inf",
                                           "3.4e38",
                                           "1e-45",
                                           "9223372036854775808",
                                           "18446744073709551616",
                                           "99999999999999999999999999999"};

class Mutator {
 public:
  Mutator(std::vector<std::string> seeds, size_t max_size, uint64_t seed)
      : seeds_(std::move(seeds)), max_size_(max_size), rng_(seed) {}

  std::string next() {
    std::string s = seeds_[rng_(static_cast<uint32_t>(seeds_.size()))];
    const uint32_t rounds = 1 + rng_(3);
    for (uint32_t i = 0; i < rounds; ++i) mutate(s);
    if (s.size() > max_size_) s.resize(max_size_);
    return s;
  }

 private:
  size_t below(size_t n) { return n == 0 ? 0 : rng_(static_cast<uint32_t>(n)); }

  void mutate(std::string& s) {
    switch (rng_(7)) {
      case 0:
        return flip_bits(s);
      case 1:
        return s.resize(below(s.size() + 1));  // truncation
      case 2:
        return splice(s);
      case 3:
        return edit_length(s);
      case 4:
        return insert_bytes(s);
      case 5:
        return (void)s.erase(below(s.size() + 1), 1 + below(16));
      default:
        return overwrite_byte(s);
    }
  }

  void flip_bits(std::string& s) {
    if (s.empty()) return;
    for (uint32_t i = 1 + rng_(4); i > 0; --i)
      s[below(s.size())] ^= static_cast<char>(1 << rng_(8));
  }

  // A prefix of this input, then a suffix of another.
  void splice(std::string& s) {
    const std::string& other = seeds_[rng_(static_cast<uint32_t>(seeds_.size()))];
    s = s.substr(0, below(s.size() + 1)) + other.substr(below(other.size() + 1));
  }

  // Text inputs carry lengths as decimal runs (LGT, sizes, counts); binary
  // ones as u16/u32 fields: edit one of either kind.
  void edit_length(std::string& s) {
    std::vector<std::pair<size_t, size_t>> runs;  // (start, length) of digit runs
    for (size_t i = 0; i < s.size();) {
      if (!std::isdigit(static_cast<unsigned char>(s[i]))) {
        ++i;
        continue;
      }
      const size_t start = i;
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
      runs.emplace_back(start, i - start);
    }
    if (runs.empty() || rng_(4) == 0) return write_binary_length(s);
    const auto [start, length] = runs[below(runs.size())];
    std::string number = kNumbers[below(kNumbers.size())];
    if (rng_(3) == 0) {  // off by one from the original
      const unsigned long long v = std::strtoull(s.substr(start, length).c_str(), nullptr, 10);
      number = std::to_string(rng_(2) ? v + 1 : v - 1);
    }
    s.replace(start, length, number);
  }

  void write_binary_length(std::string& s) {
    static const uint32_t kValues[] = {0, 1, 2, 3, 8, 11, 12, 44, 0x7f, 0xff, 0x100, 0xffff};
    if (s.empty()) return;
    const uint32_t v = kValues[below(std::size(kValues))];
    const size_t at = below(s.size());
    s[at] = static_cast<char>(v & 0xff);
    if (at + 1 < s.size()) s[at + 1] = static_cast<char>(v >> 8);
  }

  void insert_bytes(std::string& s) {
    static const char* const kTokens[] = {
        "\n",      "\r\n",  " ", "OK\n", "210 INIT 1 1 1 1\n", "\0", "CREATE ",
        "MODIFY ", "name=", "=", "#",    "\xEF\xBB\xBF"};
    const size_t at = below(s.size() + 1);
    if (rng_(2)) {
      s.insert(at, kTokens[below(std::size(kTokens))]);
      return;
    }
    std::string random(1 + below(32), '\0');
    for (char& c : random) c = static_cast<char>(rng_(256));
    s.insert(at, random);
  }

  void overwrite_byte(std::string& s) {
    static const char kBytes[] = {'\0', '\n', '\r', ' ', '0', '9', '-', '=', '\x7f', '\xff'};
    if (!s.empty()) s[below(s.size())] = kBytes[below(sizeof kBytes)];
  }

  std::vector<std::string> seeds_;
  size_t max_size_;
  pcg32 rng_;
};

std::string hex(std::string_view bytes) {
  std::string out;
  char buffer[4];
  for (size_t i = 0; i < bytes.size() && i < 512; ++i) {
    std::snprintf(buffer, sizeof buffer, "%02x", static_cast<unsigned char>(bytes[i]));
    out += buffer;
  }
  return bytes.size() > 512 ? out + "..." : out;
}

// With DTRACER_FUZZ_DUMP=<dir>, a finding's input is also written there, for
// the libFuzzer binary to replay.
void dump_input(const std::string& target, int index, const std::string& input) {
  const char* dir = std::getenv("DTRACER_FUZZ_DUMP");
  if (dir == nullptr) return;
  std::ofstream(fs::path(dir) / (target + "-" + std::to_string(index)), std::ios::binary) << input;
}

using Target = std::function<int(const uint8_t*, size_t)>;

// Runs one input; returns the finding ("" if none): a broken invariant or an
// exception the target let through.
std::string run_one(const Target& target, const std::string& input) {
  try {
    target(reinterpret_cast<const uint8_t*>(input.data()), input.size());
    return {};
  } catch (const FuzzFinding& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("escaped exception: ") + e.what();
  }
}

// The seeds, then the mutations; reports the first few findings by input.
void smoke(const std::string& target_name, const Target& target, size_t max_size, uint64_t seed) {
  set_findings_throw(true);
  const std::vector<std::string> seeds = read_corpus(target_name);
  ASSERT_FALSE(seeds.empty()) << "no seeds in " << corpus_dir(target_name);
  Mutator mutator(seeds, max_size, seed);
  int findings = 0;
  for (int i = 0; i < kMutations + static_cast<int>(seeds.size()) && findings < 3; ++i) {
    const std::string input = i < static_cast<int>(seeds.size()) ? seeds[i] : mutator.next();
    const std::string found = run_one(target, input);
    if (found.empty()) continue;
    ++findings;
    dump_input(target_name, i, input);
    ADD_FAILURE() << target_name << " input " << i << " (" << input.size()
                  << " bytes, hex): " << hex(input) << "\n"
                  << found;
  }
  set_findings_throw(false);
}

TEST(FuzzSmoke, ProtocolStream) {
  smoke("protocol_fuzz", fuzz_protocol_stream, 65536, 1);
}

TEST(FuzzSmoke, Config) {
  smoke("config_fuzz", fuzz_config, 4096, 2);
}

TEST(FuzzSmoke, SceneDecoder) {
  smoke("scene_decoder_fuzz", fuzz_scene_decoder, 65536, 3);
}

// The committed seeds are what the generators make today; run with
// DTRACER_WRITE_CORPUS=1 to rewrite them after a protocol change.
void expect_corpus_holds(const std::string& target, const std::vector<Seed>& seeds) {
  const bool write = std::getenv("DTRACER_WRITE_CORPUS") != nullptr;
  for (const Seed& seed : seeds) {
    const fs::path path = corpus_dir(target) / seed.name;
    if (write) std::ofstream(path, std::ios::binary) << seed.bytes;
    EXPECT_EQ(read_file(path), seed.bytes) << path << " is stale (DTRACER_WRITE_CORPUS=1)";
  }
}

TEST(FuzzSmoke, CorpusHoldsTheGeneratedSeeds) {
  expect_corpus_holds("protocol_fuzz", protocol_stream_seeds());
  expect_corpus_holds("scene_decoder_fuzz", scene_decoder_seeds());
  for (const char* scene : {"cornell", "cornell-mirror", "furnace", "glossy", "whitted"}) {
    const fs::path shared =
        fs::path(DTRACER_SOURCE_DIR) / "scenes" / scene / (std::string(scene) + ".cfg");
    EXPECT_EQ(read_file(corpus_dir("config_fuzz") / (std::string(scene) + ".cfg")),
              read_file(shared))
        << scene;
  }
}

// ---- Findings the fuzzers made, fixed: their minimal reproducers stay ----

// Finding render-camera-nan (tests/fuzz/crashes/protocol_fuzz-render-camera-*):
// parse_render's check_camera (core/protocol/protocol.cpp) works in double, but the
// client's CameraRays works in float. A view vector longer than ~1.8e19
// overflows glm::normalize (its squared length is inf), an up vector of
// length ~1e-30 underflows it (squared length 0): every ray direction is NaN.
// A client given such a RENDER aborts in Embree
// (bvh_intersector_hybrid.cpp:391: Assertion `all(valid, ray.valid())').
// Fix: check the camera as CameraRays computes it, or compute it in double.
TEST(FuzzFindings, RenderRefusesCamerasWhoseRaysAreNaN) {
  const char* const kLines[] = {
      // target x 1.8e19: the minimized fuzzer input
      "300 RENDER 0 5 2 2 2 0 3 1 18446744073095516155 5 0 0 0 1 4 pt 5 6 5 off .9 0 1 1024 2 "
      "thesis 0\n",
      // up (1e-30, 0, 0)
      "300 RENDER 0 8 8 4 4 0 -3 3 0 0 0 1e-30 0 0 45 rt 5 1 5 off 0.9999 0 1 1024 0 thesis 0\n",
  };
  for (const char* line : kLines) {
    protocol::MessageParser parser;
    parser.feed(line);
    const protocol::Message m = *parser.next();
    try {
      const protocol::RenderJob job = protocol::parse_render(m);
      ScopedFlushDenormals flush_denormals;  // as render_samples runs
      const CameraRays rays(job.params.camera, job.params.width, job.params.height);
      const glm::vec3 d = rays.direction(0, 0);
      EXPECT_TRUE(std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z))
          << "accepted, but the ray through (0, 0) is " << d.x << " " << d.y << " " << d.z << ": "
          << line;
    } catch (const protocol::ProtocolError& e) {
      EXPECT_EQ(e.reply(), protocol::Code::kBadLine) << e.what();  // refused: fixed
    }
  }
}

// Finding decode-area-light-unrenderable
// (tests/fuzz/crashes/scene_decoder_fuzz-area-light-*): SceneDecoder accepts
// an area light with no faces, or whose faces have zero or non-finite total
// area. The path tracer builds AreaLights on every block (core/render/render.cpp),
// and its DiscreteCdf throws std::invalid_argument ("weights sum to zero",
// "bad weight"); run_client catches that as a std::exception, logs it and
// exits 1 without the 500 ERROR the protocol asks for, and the server hands
// the blocks to the next client, which dies the same way.
// Fix: refuse such lights in the decoder (502), or send 500 from the client.
TEST(FuzzFindings, DecoderRefusesAreaLightsTheClientCannotSample) {
  auto scene_with = [](glm::vec3 a, glm::vec3 b, glm::vec3 c, std::vector<uint32_t> faces) {
    Scene s;
    test::add_triangle(s, a, b, c, test::add_material(s, test::diffuse_material(glm::vec3(0.5f))));
    s.face_normals[0] = {0, 0, 1};  // the geometric normal may be NaN; send a valid one
    s.area_lights = {AreaLight{"light", 1.0f, std::move(faces)}};
    return s;
  };
  const Scene kScenes[] = {
      scene_with({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {}),           // no faces
      scene_with({0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0}),          // zero area
      scene_with({0, 0, 0}, {3e38f, 0, 0}, {0, 3e38f, 0}, {0}),  // area overflows
  };
  for (const Scene& scene : kScenes) {
    SceneDecoder decoder;
    try {
      for (const protocol::Message& m : encode_scene(scene).messages) decoder.accept(m);
      const Scene decoded = decoder.finish().scene;
      EXPECT_NO_THROW(AreaLights{decoded}) << "accepted, but the path tracer cannot sample it";
    } catch (const protocol::ProtocolError& e) {
      EXPECT_EQ(e.reply(), protocol::Code::kBadPayload) << e.what();  // refused: fixed
    }
  }
}

// Finding render-beyond-embree-range (the protocol stream target, since its
// model renders small frames with the client's session): Embree traces only
// rays whose origin lies within +-1.844e18 (FLT_LARGE), and a client given a
// camera beyond it aborted in Embree (bvh_intersector_hybrid.cpp:391:
// Assertion `all(valid, ray.valid())'). parse_render (501) and the decoder
// (502) now refuse coordinates beyond kMaxCoordinate.
TEST(FuzzFindings, RenderRefusesCameraPositionsEmbreeCannotTrace) {
  // The fuzzer's input: the seed session's RENDER with camera x 9.2e18.
  protocol::MessageParser parser;
  parser.feed(
      "300 RENDER 0 5 2 2 2 9.223372e+18 -3 1 0.5 0.5 0 0 0 1 40 pt 5 16 5 off 0.9999 0 1 1024 42 "
      "throughput 0\n");
  EXPECT_THROW(protocol::parse_render(*parser.next()), protocol::ProtocolError);
}

}  // namespace
}  // namespace dtracer
