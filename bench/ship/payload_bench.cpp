// dtracer_payload_bench SCENE.3ds [CONFIG]: what packing the scene's payloads
// costs and saves, per message kind: raw bytes, then for zstd at several
// levels and for lz4 (and lz4hc), the packed bytes, the ratio, and compress /
// decompress MB/s (MB = 10^6 bytes of raw payload, best of 3), in this one
// thread. Also SHA-256 over the unpacked messages (the scene id) and what
// encode_scene sends in all. The data behind the choice of zstd level 3 in
// core/protocol/payload_packing.h (docs/performance.md, *Shipping the scene*).
#include <lz4.h>
#include <lz4hc.h>
#include <zstd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/loader/scene_loader.h"
#include "core/protocol/payload_packing.h"
#include "core/protocol/scene_codec.h"
#include "core/util/sha256.h"

namespace {

using namespace dtracer;
using Clock = std::chrono::steady_clock;

double best_seconds(const std::function<void()>& run) {
  double best = 1e30;
  for (int i = 0; i < 3; ++i) {
    const auto start = Clock::now();
    run();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - start).count());
  }
  return best;
}

struct Codec {
  std::string name;
  std::function<std::string(const std::string&)> pack;
  std::function<void(const std::string& packed, std::string& raw)> unpack;
};

std::vector<Codec> codecs() {
  std::vector<Codec> out;
  for (int level : {1, 3, 6, 9, 19}) {
    out.push_back({"zstd-" + std::to_string(level),
                   [level](const std::string& raw) {
                     std::string packed(ZSTD_compressBound(raw.size()), '\0');
                     packed.resize(ZSTD_compress(packed.data(), packed.size(), raw.data(),
                                                 raw.size(), level));
                     return packed;
                   },
                   [](const std::string& packed, std::string& raw) {
                     ZSTD_decompress(raw.data(), raw.size(), packed.data(), packed.size());
                   }});
  }
  for (int level : {0, 9}) {
    out.push_back(
        {level == 0 ? "lz4" : "lz4hc-9",
         [level](const std::string& raw) {
           std::string packed(LZ4_compressBound(static_cast<int>(raw.size())), '\0');
           const int n = level == 0 ? LZ4_compress_default(raw.data(), packed.data(),
                                                           int(raw.size()), int(packed.size()))
                                    : LZ4_compress_HC(raw.data(), packed.data(), int(raw.size()),
                                                      int(packed.size()), level);
           packed.resize(n);
           return packed;
         },
         [](const std::string& packed, std::string& raw) {
           LZ4_decompress_safe(packed.data(), raw.data(), int(packed.size()), int(raw.size()));
         }});
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: dtracer_payload_bench SCENE.3ds [CONFIG]\n");
    return 2;
  }
  LoadReport report;
  const std::filesystem::path config = argc > 2 ? argv[2] : "";
  const Scene scene = load_scene(argv[1], argc > 2 ? &config : nullptr, report);
  const EncodedScene encoded = encode_scene(scene);
  // The raw payloads, grouped by kind (all TEXTUREs together).
  std::map<std::string, std::vector<std::string>> kinds;
  std::string unpacked_wire;
  for (const protocol::Message& m : encoded.messages) {
    const std::string packing = m.args[m.args.size() - 2];
    const size_t raw_size = std::stoull(m.args.back());
    std::string raw =
        packing == "zstd" ? protocol::zstd_unpack(m.payload, raw_size, "bench") : m.payload;
    std::string kind(protocol::word(m.code));
    if (m.code == protocol::Code::kTexture) kind += " " + m.args[3];
    protocol::Message unpacked = m;
    unpacked.payload = raw;
    unpacked.args[unpacked.args.size() - 2] = "raw";
    unpacked_wire += protocol::format(unpacked);
    kinds[kind].push_back(std::move(raw));
  }
  std::printf(
      "%s: %zu vertices, %zu faces, %zu textures; %zu messages, %llu bytes sent "
      "(%zu unpacked)\n",
      argv[1], scene.vertices.size(), scene.faces.size(), scene.textures.size(),
      encoded.messages.size(), static_cast<unsigned long long>(encoded.wire_bytes()),
      unpacked_wire.size());
  const double hash_seconds = best_seconds([&] {
    Sha256 hash;
    hash.update(unpacked_wire);
    hash.hex_digest();
  });
  std::printf("SHA-256 of the unpacked messages: %.0f MB/s\n\n",
              unpacked_wire.size() / hash_seconds / 1e6);
  std::printf("%-20s %-8s %10s %10s %7s %9s %9s\n", "payload", "codec", "raw", "packed", "ratio",
              "pack MB/s", "unpack MB/s");
  std::map<std::string, std::pair<uint64_t, uint64_t>> totals;  // codec: raw, packed
  std::map<std::string, std::pair<double, double>> times;
  for (const auto& [kind, payloads] : kinds) {
    uint64_t raw_bytes = 0;
    for (const std::string& p : payloads) raw_bytes += p.size();
    for (const Codec& codec : codecs()) {
      std::vector<std::string> packed(payloads.size());
      const double pack = best_seconds([&] {
        for (size_t i = 0; i < payloads.size(); ++i) packed[i] = codec.pack(payloads[i]);
      });
      std::vector<std::string> back(payloads.size());
      for (size_t i = 0; i < payloads.size(); ++i) back[i].resize(payloads[i].size());
      const double unpack = best_seconds([&] {
        for (size_t i = 0; i < payloads.size(); ++i) codec.unpack(packed[i], back[i]);
      });
      if (back != payloads)
        std::fprintf(stderr, "%s: %s does not round-trip\n", kind.c_str(), codec.name.c_str());
      uint64_t packed_bytes = 0;
      for (const std::string& p : packed) packed_bytes += p.size();
      totals[codec.name].first += raw_bytes;
      totals[codec.name].second += packed_bytes;
      times[codec.name].first += pack;
      times[codec.name].second += unpack;
      std::printf("%-20s %-8s %10llu %10llu %7.2f %9.0f %9.0f\n", kind.c_str(), codec.name.c_str(),
                  static_cast<unsigned long long>(raw_bytes),
                  static_cast<unsigned long long>(packed_bytes),
                  double(raw_bytes) / double(std::max<uint64_t>(packed_bytes, 1)),
                  raw_bytes / pack / 1e6, raw_bytes / unpack / 1e6);
    }
  }
  std::printf("\n%-20s %-8s %10s %10s %7s %9s %9s\n", "all payloads", "codec", "raw", "packed",
              "ratio", "pack MB/s", "unpack MB/s");
  for (const Codec& codec : codecs()) {
    const auto [raw, packed] = totals[codec.name];
    std::printf("%-20s %-8s %10llu %10llu %7.2f %9.0f %9.0f\n", "", codec.name.c_str(),
                static_cast<unsigned long long>(raw), static_cast<unsigned long long>(packed),
                double(raw) / double(packed), raw / times[codec.name].first / 1e6,
                raw / times[codec.name].second / 1e6);
  }
  return 0;
}
