// The server's command line: a contract that scripts and tests rely on.
//   dtracer_server [PORT] SCENE.3ds [CONFIG] [W H] [options]
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/frame/render_params.h"
#include "server/farm/render_server.h"

namespace dtracer {

struct ServerCommand {
  std::filesystem::path scene;
  std::optional<std::filesystem::path> config;
  std::optional<uint16_t> port;  // none: an ephemeral port
  std::string listen_address = "127.0.0.1";
  std::string token;
  bool headless = false;
  bool describe = false;  // print what the scene loaded to, and exit
  uint32_t local_clients = 0;
  uint32_t remote_clients = 0;  // --clients K: wait for K more clients to connect
  std::vector<std::filesystem::path> outputs;  // may hold %d-style frame numbers (%04d)
  uint32_t max_failures = 0;     // --max-failures: protocol failures before an address is refused
  double client_timeout = 30.0;  // seconds a client that owes work may stay silent
  int keepalive = 10;            // --keepalive: idle seconds before TCP keepalive probes; 0 = off
  // Sequences (headless): a camera path, how to walk it, and whether to skip
  // frames whose files are already on disk.
  std::optional<std::filesystem::path> camera_path;
  enum class Mode { kFrames, kAnimation, kRealtime } mode = Mode::kFrames;
  double fps = 25.0;
  bool resume = false;
  // The display (without --headless).
  std::filesystem::path screenshot;  // save the whole window as PNG after the first refined frame
  uint32_t exit_after_frames = 0;    // 0: run until the window closes
  std::filesystem::path gui_script;  // timed actions (docs/gui.md)
  uint32_t window_width = 1280, window_height = 800;
  RenderParams params;  // camera filled in later from the scene
};

// The server's options as the command asks for them; `init` announces the
// command's render size and `camera`.
ServerOptions server_options(const ServerCommand& command, const CameraView& camera);

// Parses argv. Returns nullopt after printing help or an error (the exit
// code is then in `exit_code`).
std::optional<ServerCommand> parse_server_command(int argc, char** argv, int& exit_code);

}  // namespace dtracer
