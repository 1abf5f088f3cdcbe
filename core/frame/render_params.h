// What one frame is rendered with: everything the 300 RENDER line carries.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "core/frame/block_grid.h"
#include "core/scene/camera_ray.h"

namespace dtracer {

enum class Algorithm : uint8_t { kRayTracing, kPathTracing };

// Adaptive sampling method (thesis "PSM", extended; see core/adaptive/adaptive.h):
// kOff takes exactly spp samples per pixel.
enum class PilotMethod : uint8_t { kOff, kSnr, kContrast, kHalfBuffer, kInterval };

// Each enum's names, as the command line, the settings file and the protocol
// spell them, in the order the user interface lists them.
template <typename Enum>
using NameTable = std::span<const std::pair<std::string_view, Enum>>;

template <typename Enum>
std::string_view name_of(NameTable<Enum> names, Enum value) {
  for (const auto& [name, v] : names) {
    if (v == value) return name;
  }
  return names.front().first;
}

template <typename Enum>
std::optional<Enum> value_named(NameTable<Enum> names, std::string_view name) {
  for (const auto& [n, v] : names) {
    if (n == name) return v;
  }
  return std::nullopt;
}

// "a, b or c", for error messages.
template <typename Enum>
std::string name_list(NameTable<Enum> names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 < names.size() ? ", " : " or ";
    out += names[i].first;
  }
  return out;
}

inline constexpr std::array<std::pair<std::string_view, PilotMethod>, 5> kPilotMethodNames = {{
    {"off", PilotMethod::kOff},
    {"snr", PilotMethod::kSnr},
    {"contrast", PilotMethod::kContrast},
    {"halfbuffer", PilotMethod::kHalfBuffer},
    {"interval", PilotMethod::kInterval},
}};

inline std::string_view pilot_method_name(PilotMethod method) {
  return name_of<PilotMethod>(kPilotMethodNames, method);
}
inline std::optional<PilotMethod> pilot_method_from_name(std::string_view name) {
  return value_named<PilotMethod>(kPilotMethodNames, name);
}
inline std::string pilot_method_list() {
  return name_list<PilotMethod>(kPilotMethodNames);
}

// How a path tracer's path ends (docs/accuracy.md measures both):
// kThesis   absorption is one of the events (thesis §4.4): at every hit the
//           path survives with the surface's albedo and keeps a throughput <= 1.
// kThroughput  the event is chosen among the scattering events only, the path
//           carries the albedo; after PathTracer::kRouletteStart events it
//           survives with probability max-channel(throughput x albedo).
enum class Roulette : uint8_t { kThesis, kThroughput };

inline constexpr std::array<std::pair<std::string_view, Roulette>, 2> kRouletteNames = {{
    {"throughput", Roulette::kThroughput},
    {"thesis", Roulette::kThesis},
}};

// Every limit below holds whoever sets the value (command line, GUI,
// settings file, an INIT or RENDER line: 506 LIMIT).
//
// Images larger than this on a side are refused (keeps pixel counts in uint32).
inline constexpr uint32_t kMaxImageSide = 32768;
// Blocks of more pixels than this (4096 x 4096) are refused: a client holds
// a block's per-pixel state, about 100 bytes a pixel when adaptive, so a
// frame-sized block of 32768 x 32768 was a bad_alloc.
inline constexpr uint64_t kMaxBlockPixels = uint64_t{1} << 24;
// The most samples a pixel may take.
inline constexpr uint32_t kMaxSpp = 1u << 20;
// The deepest Whitted ray tree and the most scattering events of a path. A
// client holds a stack of D + 2 packets (whitted.h), about 300 bytes each, so
// D is memory that a RENDER line asks for; and a path in a closed white box
// ends only at B. 64 levels of mirrors of reflection 0.9 still carry 0.1 % of
// the light.
inline constexpr uint32_t kMaxDepth = 64;
inline constexpr uint32_t kMaxBounces = 1024;

struct RenderParams {
  uint32_t width = 320;
  uint32_t height = 240;
  uint32_t block_width = 32;
  uint32_t block_height = 32;
  Algorithm algorithm = Algorithm::kRayTracing;
  uint32_t depth = 5;    // Whitted branching depth D
  uint32_t spp = 1;      // samples per pixel (the maximum once adaptive)
  uint32_t bounces = 5;  // path tracing scattering events B
  Roulette roulette = Roulette::kThroughput;
  PilotMethod pilot = PilotMethod::kOff;
  double confidence = 0.9999;  // CI level for adaptive stopping
  double time_limit = 0.0;     // seconds per frame, 0 = none
  // The RMSE a frame stops at (0 = none): with an adaptive method, each
  // pixel's stop becomes its share of this target (core/adaptive/adaptive.h,
  // target_excess) in place of the method's own test.
  double target_error = 0.0;
  float range = 1.0f;  // display range of PNG/BMP and the viewer: clamp(L / range)
  // The range the adaptive stop judges at: its statistics see clamp(L / stop_range),
  // and a pixel of n samples stops once its interval spans less than sqrt(n / spp)
  // 8-bit sRGB levels of that mapping (core/adaptive/adaptive.h). Much wider than
  // the display range, so that the stop can fire within a few hundred samples and
  // sees the radiance above 1; 1024 measured best with contrast, the server's
  // default method (docs/accuracy.md).
  float stop_range = 1024.0f;
  uint64_t seed = 0;  // frame seed: same seed, same image
  CameraView camera;
};

// The frame's blocks for these parameters: the one place a frame's grid is built.
inline BlockGrid block_grid(const RenderParams& p) {
  return BlockGrid(p.width, p.height, p.block_width, p.block_height);
}

}  // namespace dtracer
