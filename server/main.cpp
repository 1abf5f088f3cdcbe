// dtracer_server: loads the scene, serves it to clients, and (headless)
// renders one frame or a camera-path sequence to the -o files.
#include <chrono>
#include <condition_variable>
#include <iostream>
#include <mutex>
#include <optional>
#include <stop_token>
#include <thread>

#include "core/image/image_io.h"
#include "core/loader/scene_loader.h"
#include "core/util/error.h"
#include "server/app/sequence.h"
#include "server/app/server_cli.h"
#include "server/display/interactive.h"
#include "server/farm/local_clients.h"
#include "server/farm/render_server.h"

namespace dtracer {
namespace {

// Waits for the clients the command asked for; gives up (false) when local
// clients have exited before getting the scene, so a broken client never
// leaves the server hanging.
bool wait_for_clients(RenderServer& server, const ServerCommand& command,
                      std::optional<LocalClients>& local) {
  const size_t wanted = std::max<size_t>(1, size_t{command.local_clients} + command.remote_clients);
  std::cerr << "dtracer_server: listening on " << command.listen_address << ":" << server.port()
            << ", waiting for " << wanted << " client(s)\n";
  while (!server.wait_for_ready_clients(wanted, std::chrono::milliseconds(200))) {
    if (local && command.remote_clients == 0 && local->exited() > 0) {
      std::cerr << "dtracer_server: a local client exited before it received the scene: "
                << local->exits() << "\n";
      return false;
    }
  }
  return true;
}

// With local clients only, nobody else is coming: once every one of them
// has exited (a crash, an OOM kill) the frame would wait for ever, so the
// server stops, saying what became of them. Polled, as wait_for_clients does.
class LocalClientWatch {
 public:
  LocalClientWatch(RenderServer& server, LocalClients& local)
      : thread_([&server, &local, this](std::stop_token stop) {
          std::unique_lock<std::mutex> lock(mutex_);
          while (
              !wake_.wait_for(lock, stop, std::chrono::milliseconds(200), [] { return false; })) {
            if (stop.stop_requested()) return;
            if (local.exited() < local.count()) continue;
            return server.stop("every local client exited (" + local.exits() +
                               "); no client is left to render the frame");
          }
        }) {}

 private:
  std::mutex mutex_;
  std::condition_variable_any wake_;  // woken only by the jthread's stop request
  std::jthread thread_;               // last: stopped and joined before the rest goes
};

void describe_scene(const Scene& scene, const CameraView& camera, std::ostream& out) {
  out << scene.vertices.size() << " vertices, " << scene.faces.size() << " faces, "
      << (scene.face_smooth.empty() ? "all flat" : "some smooth") << ", "
      << scene.textures.size() << " texture(s)\n";
  for (const Object& o : scene.objects) {
    out << "object   " << o.name << ": " << o.face_count << " faces\n";
  }
  for (const Material& m : scene.materials) {
    out << "material " << m.name << ": kd " << m.diffuse.x << " " << m.diffuse.y << " "
        << m.diffuse.z << ", ks " << m.specular.x << " " << m.specular.y << " " << m.specular.z
        << ", n " << m.exponent << ", r " << m.reflection << ", t " << m.refraction << ", ior "
        << m.ior << (m.texture >= 0 ? ", texture " + m.texture_file : "") << "\n";
  }
  for (const PointLight& l : scene.lights) {
    out << "light    " << l.name << ": at " << l.position.x << " " << l.position.y << " "
        << l.position.z << ", I " << l.intensity.x << " " << l.intensity.y << " "
        << l.intensity.z << " W/sr\n";
  }
  for (const AreaLight& a : scene.area_lights) {
    out << "arealight " << a.name << ": " << a.faces.size() << " faces, P " << a.power << "\n";
  }
  out << "camera   at " << camera.position.x << " " << camera.position.y << " "
      << camera.position.z << " looking at " << camera.target.x << " " << camera.target.y << " "
      << camera.target.z << ", vertical fov " << camera.vertical_fov_degrees << "\n";
}

int run(const ServerCommand& command) {
  // A wrong --listen or a port in use is known before the scene loads, which
  // may take minutes; the server binds again below (a port taken in between
  // fails there, with the same message).
  if (!command.describe) check_listen(command.listen_address, command.port.value_or(0));
  LoadReport report;
  const std::filesystem::path* config = command.config ? &*command.config : nullptr;
  const Scene scene = load_scene(command.scene, config, report);
  for (const std::string& warning : report.warnings) std::cerr << "warning: " << warning << "\n";
  if (command.describe) {
    describe_scene(scene, initial_camera(scene, command.params.width, command.params.height),
                   std::cout);
    return 0;
  }
  if (!command.headless) {
    InteractiveOptions display;
    display.screenshot = command.screenshot;
    display.exit_after_frames = command.exit_after_frames;
    display.gui_script = command.gui_script;
    display.window_width = static_cast<int>(command.window_width);
    display.window_height = static_cast<int>(command.window_height);
    return serve_interactive(command, scene, display);
  }
  for (const auto& output : command.outputs) image_format_for(frame_file(output, 0));  // fail early

  RenderParams params = command.params;
  params.camera = initial_camera(scene, params.width, params.height);
  ServerOptions options = server_options(command, params.camera);
  options.stop_on_signals = true;  // SIGTERM, SIGINT: QUIT to the clients, then exit

  std::optional<LocalClients> local;  // declared first: reaped after the server says QUIT
  RenderServer server(scene, options, std::cerr);
  if (command.local_clients > 0) {
    local.emplace(LocalClients::default_client_exe(), server.port(), command.local_clients,
                  command.token);
  }
  if (!wait_for_clients(server, command, local)) return 1;
  std::optional<LocalClientWatch> watch;  // after the server: stopped before its QUIT
  if (local && command.remote_clients == 0) watch.emplace(server, *local);

  return run_headless(command, server, params);
}

}  // namespace
}  // namespace dtracer

int main(int argc, char** argv) {
  int exit_code = 0;
  const auto command = dtracer::parse_server_command(argc, argv, exit_code);
  if (!command) return exit_code;
  try {
    return dtracer::run(*command);
  } catch (const dtracer::ServerStopped& stopped) {
    // The clients were told QUIT and have been waited for; the frames are
    // not finished, which the exit status says as a shell would (128 + signal),
    // or 1 when no signal stopped it (every local client had exited).
    std::cerr << "dtracer_server: " << stopped.what() << "\n";
    return stopped.signal() > 0 ? 128 + stopped.signal() : 1;
  } catch (const std::exception& error) {
    std::cerr << "dtracer_server: " << error.what() << "\n";
    return 1;
  }
}
