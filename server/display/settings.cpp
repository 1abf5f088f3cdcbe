#include "server/display/settings.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <optional>
#include <string>

#include "core/frame/render_params.h"
#include "core/util/error.h"
#include "core/util/size_text.h"

namespace dtracer {
namespace {

template <typename T>
T parse(std::string_view name, std::string_view text) {
  T value{};
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || text.empty()) {
    throw InputError(std::string(name) + ": '" + std::string(text) + "' is not a number");
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(value)) {
      throw InputError(std::string(name) + ": '" + std::string(text) + "' is not finite");
    }
  }
  return value;
}

void parse_block_size(std::string_view text, RenderParams& params) {
  uint32_t width = 0, height = 0;
  if (!parse_size(text, width, height)) {
    throw InputError("block: '" + std::string(text) + "' is not WxH (two positive whole numbers)");
  }
  params.block_width = width;
  params.block_height = height;
}

bool parse_switch(std::string_view name, std::string_view text) {
  if (text == "on" || text == "1") return true;
  if (text == "off" || text == "0") return false;
  throw InputError(std::string(name) + ": '" + std::string(text) + "' is not on or off");
}

}  // namespace

RenderParams preview_params(const RenderParams& user, uint32_t scale) {
  RenderParams preview = user;
  scale = std::max(scale, 1u);
  preview.width = (user.width + scale - 1) / scale;
  preview.height = (user.height + scale - 1) / scale;
  preview.block_width = std::min(user.block_width, preview.width);
  preview.block_height = std::min(user.block_height, preview.height);
  preview.spp = 1;
  preview.depth = std::min(user.depth, 2u);
  preview.bounces = std::min(user.bounces, 2u);
  preview.time_limit = 0.0;
  preview.target_error = 0.0;
  preview.pilot = PilotMethod::kOff;  // one sample leaves nothing to adapt
  return preview;
}

double preview_max_age(double last_preview_seconds) {
  return std::max(0.25, 2.0 * last_preview_seconds);
}

std::optional<uint32_t> next_refinement(const RenderParams& user, uint32_t shown,
                                        uint32_t refine_spp, double estimated_rmse) {
  if (shown >= refine_spp || user.time_limit > 0.0) return std::nullopt;
  if (user.target_error > 0.0 && estimated_rmse <= user.target_error) return std::nullopt;
  return std::min(2 * shown, refine_spp);
}

bool same_settings(const RenderParams& a, const RenderParams& b) {
  return a.width == b.width && a.height == b.height && a.block_width == b.block_width &&
         a.block_height == b.block_height && a.algorithm == b.algorithm && a.depth == b.depth &&
         a.spp == b.spp && a.bounces == b.bounces && a.roulette == b.roulette &&
         a.pilot == b.pilot && a.confidence == b.confidence && a.time_limit == b.time_limit &&
         a.target_error == b.target_error && a.seed == b.seed &&
         (a.pilot == PilotMethod::kOff || a.stop_range == b.stop_range);
}

void clamp_settings(DisplaySettings& s) {
  RenderParams& p = s.render;
  p.depth = std::min(p.depth, kMaxDepth);
  p.bounces = std::min(p.bounces, kMaxBounces);
  p.spp = std::clamp(p.spp, 1u, kMaxSpp);
  p.block_width = std::clamp(p.block_width, 1u, std::max(1u, p.width));
  p.block_height = std::clamp(p.block_height, 1u, std::max(1u, p.height));
  p.block_height =
      static_cast<uint32_t>(std::min<uint64_t>(p.block_height, kMaxBlockPixels / p.block_width));
  p.confidence = std::clamp(p.confidence, 0.5, 0.999999);
  p.time_limit = std::clamp(p.time_limit, 0.0, 86400.0);
  p.target_error = std::clamp(p.target_error, 0.0, 1e6);
  p.range = std::clamp(p.range, 1e-6f, 1e6f);
  p.stop_range = std::clamp(p.stop_range, 1e-6f, 1e6f);
  s.speed = std::clamp(s.speed, 0.01f, 100.0f);
  s.refine_spp = std::min(s.refine_spp, kMaxSpp);
  s.preview_scale = std::clamp(s.preview_scale, 1u, 4u);
}

void apply_setting(DisplaySettings& s, std::string_view name, std::string_view value) {
  RenderParams& p = s.render;
  if (name == "algorithm") {
    if (value != "rt" && value != "pt")
      throw InputError("algorithm: '" + std::string(value) + "' is not rt or pt");
    p.algorithm = value == "pt" ? Algorithm::kPathTracing : Algorithm::kRayTracing;
  } else if (name == "depth") {
    p.depth = parse<uint32_t>(name, value);
  } else if (name == "spp") {
    p.spp = parse<uint32_t>(name, value);
  } else if (name == "bounces") {
    p.bounces = parse<uint32_t>(name, value);
  } else if (name == "roulette") {
    const std::optional<Roulette> roulette = value_named<Roulette>(kRouletteNames, value);
    if (!roulette) {
      throw InputError("roulette: '" + std::string(value) + "' is not " +
                       name_list<Roulette>(kRouletteNames));
    }
    p.roulette = *roulette;
  } else if (name == "pilot") {
    const std::optional<PilotMethod> method = pilot_method_from_name(value);
    if (!method) {
      throw InputError("pilot: '" + std::string(value) + "' is not " + pilot_method_list());
    }
    p.pilot = *method;
  } else if (name == "ci") {
    p.confidence = parse<double>(name, value);
  } else if (name == "time_limit") {
    p.time_limit = parse<double>(name, value);
  } else if (name == "target_error") {
    p.target_error = parse<double>(name, value);
  } else if (name == "seed") {
    p.seed = parse<uint64_t>(name, value);
  } else if (name == "block") {
    parse_block_size(value, p);
  } else if (name == "range") {
    p.range = parse<float>(name, value);
  } else if (name == "stop_range") {
    p.stop_range = parse<float>(name, value);
  } else if (name == "zoom") {
    if (value != "fit" && value != "1")
      throw InputError("zoom: '" + std::string(value) + "' is not fit or 1");
    s.zoom = value == "fit" ? Zoom::kFit : Zoom::kActual;
  } else if (name == "preview") {
    s.preview_while_moving = parse_switch(name, value);
  } else if (name == "speed") {
    s.speed = parse<float>(name, value);
  } else if (name == "refine") {
    s.refine_spp = parse<uint32_t>(name, value);
  } else if (name == "preview_scale") {
    s.preview_scale = parse<uint32_t>(name, value);
  } else {
    throw InputError(
        "'" + std::string(name) +
        "' is not a setting (algorithm, depth, spp, bounces, roulette, pilot, ci, time_limit, "
        "target_error, seed, "
        "block, range, stop_range, zoom, preview, preview_scale, speed, refine)");
  }
  clamp_settings(s);
}

}  // namespace dtracer
