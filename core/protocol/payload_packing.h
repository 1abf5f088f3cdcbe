// How a scene message's payload travels (docs/protocol.md, *Packing*): as it
// is (`raw`) or compressed with zstd (`zstd`). The server packs each payload
// once, when it loads the scene, and sends the packed bytes to every client;
// a client unpacks into exactly the raw size the line declared, which it has
// checked against its decode limits first, so no payload can make it
// allocate more than an unpacked one could.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace dtracer::protocol {

enum class Packing : uint8_t { kRaw, kZstd };

std::string_view packing_word(Packing packing);  // "raw", "zstd"
std::optional<Packing> packing_from_word(std::string_view word);

// zstd's level for scene payloads. Level 3 (zstd's default) shrinks Sponza's
// payloads 2.41x (lz4: 1.60x) and unpacks at about 500 MB/s, faster than a
// 1 Gbit/s link delivers; level 9 saves 7 % more for three times the
// server's packing time, level 19 23 % more for fifty times (measured with
// dtracer_payload_bench: docs/performance.md, *Shipping the scene*).
inline constexpr int kZstdLevel = 3;

// `raw` compressed, or nullopt when that would not save at least an eighth:
// below that the client's unpacking costs about what the link saves.
std::optional<std::string> zstd_pack(std::string_view raw);

// The `raw_size` bytes that `packed` holds. A corrupt stream, or one that
// unpacks to another size than declared, throws ProtocolError 502 naming
// `what`. The caller has bounded raw_size: it is allocated up front.
std::string zstd_unpack(std::string_view packed, size_t raw_size, std::string_view what);

}  // namespace dtracer::protocol
