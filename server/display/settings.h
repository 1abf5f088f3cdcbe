// What the user can set in the display, and the cheap variant of the render
// settings used while the camera moves.
#pragma once

#include <optional>
#include <string_view>

#include "core/frame/render_params.h"
#include "server/display/layout.h"

namespace dtracer {

struct DisplaySettings {
  // The user's settings; the camera comes from the controller. `range` is
  // the display's clamp(L / range), which the shader applies at once.
  RenderParams render;
  Zoom zoom = Zoom::kFit;
  bool preview_while_moving = true;
  float speed = 1.0f;  // camera speed multiplier
  // While the camera is still, passes of 2, 4, 8, ... times the samples per
  // pixel follow the frame up to this many (0: none).
  uint32_t refine_spp = 0;
  // Previews render 1/preview_scale of the width and of the height (1 to 4),
  // each of their pixels shown as preview_scale x preview_scale: at 2 a
  // quarter of the rays (2.6x the previews a second at 640x480 on 2 cores,
  // docs/gui.md).
  uint32_t preview_scale = 2;
};

// While the camera moves: 1 sample per pixel (no pilot method), Whitted depth
// and path bounces capped at 2, no time limit, the width and height divided
// by `scale` (rounded up; the same camera and blocks). Same algorithm, so the
// preview looks like the refined frame, only noisier, coarser or with fewer
// reflections.
RenderParams preview_params(const RenderParams& user, uint32_t scale);

// How old an unfinished preview may get before a moving camera replaces it:
// 0.25 s, or on a farm whose previews take longer, twice the last one's time.
// Blocks come back top row first, so a preview replaced before it completes
// only ever changes the top of the image; a slow farm's previews run to the
// end instead, and the image follows the camera whole, at the farm's rate.
double preview_max_age(double last_preview_seconds);

// The samples per pixel of the refinement pass after one of `shown` spp, or
// none: none past `refine_spp`, none under a time limit (a frame already
// spends its time) and none once the frame's estimated RMSE meets the target
// error. A pass renders the frame again from its first sample, so a pass of
// N spp is the headless render of N, pixel for pixel; doubling keeps the
// passes before the last under half the work.
std::optional<uint32_t> next_refinement(const RenderParams& user, uint32_t shown,
                                        uint32_t refine_spp, double estimated_rmse);

// The render settings of two frames agree (the camera aside). The display
// range is the shader's alone and never needs a new frame; the stop range
// counts only for adaptive pilot methods, whose stopping decisions use it.
bool same_settings(const RenderParams& a, const RenderParams& b);

// Keeps values in the ranges the protocol accepts (the panel's fields let a
// user type anything).
void clamp_settings(DisplaySettings& settings);

// `set NAME VALUE` of a GUI script. Names: algorithm (rt|pt), depth, spp,
// bounces, roulette (throughput|thesis), pilot (off|snr|contrast|halfbuffer|interval),
// ci, time_limit, target_error, seed, block (WxH), range, stop_range, zoom (fit|1), preview
// (on|off), speed, refine (spp). Throws InputError("NAME: problem") for an unknown name or a bad
// value.
void apply_setting(DisplaySettings& settings, std::string_view name, std::string_view value);

}  // namespace dtracer
