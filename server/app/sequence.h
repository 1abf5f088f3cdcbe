// Headless rendering: one frame, or a sequence along a camera path (every
// control point, an animation at --fps, or real time), written to numbered
// files atomically, resumable, with a progress line on the terminal.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

#include "core/scene/camera_path.h"
#include "server/app/server_cli.h"
#include "server/farm/render_server.h"

namespace dtracer {

struct SequenceFrame {
  uint32_t index = 0;
  CameraView camera;
};

// The frames of --mode frames (one per control point) or animation (t from
// the path's start in steps of 1/fps, its end included when it falls on one).
std::vector<SequenceFrame> plan_sequence(const CameraPath& path, ServerCommand::Mode mode,
                                         double fps, const glm::vec3& up);

// `pattern` with a printf-style frame number (%d, %04d, ...) filled in; a
// pattern without one is returned as it is. Throws InputError for any other
// % conversion.
std::filesystem::path frame_file(const std::filesystem::path& pattern, uint32_t index);

// Renders what the command asks on the server's clients and writes the -o
// files; returns the exit code.
int run_headless(const ServerCommand& command, RenderServer& server, const RenderParams& params);

}  // namespace dtracer
