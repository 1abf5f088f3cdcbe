// The desktop display: a GLFW window showing the frame as blocks arrive,
// an interactive camera and an ImGui panel for every parameter.
#pragma once

#include <cstdint>
#include <filesystem>

#include "core/scene/scene.h"
#include "server/app/server_cli.h"
#include "server/farm/render_server.h"

namespace dtracer {

// What the display takes beyond ServerCommand (the CLI fills it; tests set it).
struct InteractiveOptions {
  // --screenshot FILE: the whole window (panel included) as PNG, once the
  // first refined frame is complete and the GUI script, if any, has ended.
  std::filesystem::path screenshot;
  // --exit-after-frames N: close once N refined frames are complete (and the
  // script and the screenshot are done). 0 = run until the window closes.
  uint32_t exit_after_frames = 0;
  // --gui-script FILE: timed actions (server/display/script.h); checked before the
  // window opens.
  std::filesystem::path gui_script;
  // --window WxH: the window's size (the render size is W H of the command).
  int window_width = 1280;
  int window_height = 800;
};

// Runs the window until it is closed (or --exit-after-frames is reached);
// returns the process exit code: 0, 1 if a GUI script command failed, 3 if
// there is no display or no OpenGL 3.3. `server` already listens; clients
// connect to it at any time. Throws InputError for a bad script or path file.
int run_interactive(const ServerCommand& command, const Scene& scene, RenderServer& server,
                    const InteractiveOptions& options);
// The same with default InteractiveOptions.
int run_interactive(const ServerCommand& command, const Scene& scene, RenderServer& server);

// Everything the non-headless server does after loading the scene: starts
// the RenderServer (listen address, port, token and INIT from `command`, the
// camera from the scene) and the --local-clients, then run_interactive. The
// window opens at once; clients join whenever they are ready.
int serve_interactive(const ServerCommand& command, const Scene& scene,
                      const InteractiveOptions& options);

}  // namespace dtracer
