#include "server/display/interactive.h"

#include <iostream>
#include <optional>

#include "core/loader/scene_loader.h"
#include "server/display/app.h"
#include "server/display/script.h"
#include "server/display/window.h"
#include "server/farm/local_clients.h"

namespace dtracer {
namespace {

std::vector<ScriptCommand> load_script(const InteractiveOptions& options) {
  if (options.gui_script.empty()) return {};
  return load_gui_script(options.gui_script);
}

int run_display(const ServerCommand& command, const Scene& scene, RenderServer& server,
                const InteractiveOptions& options, std::vector<ScriptCommand> script) {
  try {
    DisplayApp app(command, scene, server, options, std::move(script), std::cerr);
    return app.run();
  } catch (const DisplayUnavailable& error) {
    std::cerr << "dtracer_server: " << error.what()
              << "; use --headless -o FILE to render without a window\n";
    return 3;
  }
}

}  // namespace

int run_interactive(const ServerCommand& command, const Scene& scene, RenderServer& server,
                    const InteractiveOptions& options) {
  // A bad script fails here, before a window flashes up.
  return run_display(command, scene, server, options, load_script(options));
}

int run_interactive(const ServerCommand& command, const Scene& scene, RenderServer& server) {
  return run_interactive(command, scene, server, InteractiveOptions{});
}

int serve_interactive(const ServerCommand& command, const Scene& scene,
                      const InteractiveOptions& options) {
  std::vector<ScriptCommand> script = load_script(options);  // before any client starts
  const ServerOptions options_for_server = server_options(
      command, initial_camera(scene, command.params.width, command.params.height));
  std::optional<LocalClients> local;  // declared first: reaped after the server says QUIT
  RenderServer server(scene, options_for_server, std::cerr);
  std::cerr << "dtracer_server: listening on " << command.listen_address << ":" << server.port()
            << "\n";
  if (command.local_clients > 0) {
    local.emplace(LocalClients::default_client_exe(), server.port(), command.local_clients,
                  command.token);
  }
  return run_display(command, scene, server, options, std::move(script));
}

}  // namespace dtracer
