// The desktop display: a GLFW window showing the frame as blocks arrive,
// an interactive camera and an ImGui panel for every parameter.
#pragma once

#include "core/scene.h"
#include "server/render_server.h"
#include "server/server_cli.h"

namespace dtracer {

// Runs the window until it is closed (or --exit-after-frames is reached);
// returns the process exit code. `server` already listens; clients connect
// to it at any time.
int run_interactive(const ServerCommand& command, const Scene& scene, RenderServer& server);

}  // namespace dtracer
