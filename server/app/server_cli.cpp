#include "server/app/server_cli.h"

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>

#include "core/frame/render_params.h"
#include "core/util/size_text.h"

namespace dtracer {
namespace {

// The thesis's positional forms: [PORT] SCENE.3ds [CONFIG] [W H].
void interpret_positionals(const std::vector<std::string>& words, ServerCommand& command) {
  size_t i = 0;
  uint32_t number = 0;
  if (i < words.size() && parse_uint(words[i], number)) {
    if (number == 0 || number > 65535) throw CLI::ValidationError("PORT", "must be 1..65535");
    command.port = static_cast<uint16_t>(number);
    ++i;
  }
  if (i >= words.size()) throw CLI::ValidationError("SCENE", "a .3ds file is required");
  command.scene = words[i++];
  if (i < words.size() && !parse_uint(words[i], number)) command.config = words[i++];
  if (i + 2 == words.size()) {
    uint32_t w = 0, h = 0;
    if (!parse_uint(words[i], w) || !parse_uint(words[i + 1], h) || w == 0 || h == 0) {
      throw CLI::ValidationError(
          "W H", "'" + words[i] + " " + words[i + 1] + "' are not two positive whole numbers");
    }
    command.params.width = w;
    command.params.height = h;
    i += 2;
  }
  if (i != words.size()) {
    throw CLI::ValidationError(
        "arguments", "unexpected '" + words[i] + "' (usage: [PORT] SCENE.3ds [CONFIG] [W H])");
  }
}

template <typename Enum>
std::vector<std::string> names_of(NameTable<Enum> table) {
  std::vector<std::string> names;
  for (const auto& [name, value] : table) names.emplace_back(name);
  return names;
}

// CLI::PositiveNumber lets "nan" and "inf" through, which RENDER refuses.
const CLI::Validator kFinitePositive(
    [](const std::string& text) -> std::string {
      float value = 0.0f;
      if (!CLI::detail::lexical_cast(text, value) || !std::isfinite(value) || !(value > 0.0f))
        return "'" + text + "' is not a finite positive number";
      return {};
    },
    "POSITIVE");
const CLI::Validator kFiniteNonNegative(
    [](const std::string& text) -> std::string {
      double value = 0.0;
      if (!CLI::detail::lexical_cast(text, value) || !std::isfinite(value) || !(value >= 0.0))
        return "'" + text + "' is not a finite number >= 0";
      return {};
    },
    "NONNEGATIVE");

}  // namespace

ServerOptions server_options(const ServerCommand& command, const CameraView& camera) {
  ServerOptions options;
  options.listen_address = command.listen_address;
  options.port = command.port.value_or(0);
  options.token = command.token;
  options.client_timeout = command.client_timeout;
  options.keepalive = command.keepalive;
  options.max_failures = command.max_failures;
  options.init = command.params;
  options.init.camera = camera;
  return options;
}

std::optional<ServerCommand> parse_server_command(int argc, char** argv, int& exit_code) {
  ServerCommand command;
  RenderParams& p = command.params;
  p.width = 640;
  p.height = 480;
  CLI::App app{
      "dtracer display server: loads a 3DS scene and its config, ships it to compute clients "
      "over TCP and assembles the frame they render.\n"
      "Usage: dtracer_server [PORT] SCENE.3ds [CONFIG] [W H] [options]"};
  std::vector<std::string> positionals;
  app.add_option("words", positionals, "[PORT] SCENE.3ds [CONFIG] [W H]")->required();
  std::string size, block = "32x32", algorithm = "rt", psm = "interval";
  std::string roulette{name_of<Roulette>(kRouletteNames, p.roulette)};
  uint32_t port = 0;
  app.add_option("--size", size, "render size WxH (the flag form of W H; default 640x480)");
  app.add_option("--port", port, "TCP port to listen on (default: PORT, else an ephemeral one)")
      ->check(CLI::Range(1, 65535));
  app.add_option("--listen", command.listen_address,
                 "host name or address to listen on (default loopback 127.0.0.1; 0.0.0.0 or :: "
                 "for every interface)");
  app.add_option("--token", command.token,
                 "shared token clients must present in HELLO (default: $DTRACER_TOKEN)");
  app.add_flag("--headless", command.headless, "render without a window and write -o files");
  app.add_flag("--describe", command.describe,
               "print what the scene loaded to (objects, materials, lights, camera) and exit");
  app.add_option("--local-clients", command.local_clients,
                 "start K dtracer_client processes on loopback");
  app.add_option("--clients", command.remote_clients, "wait for K clients to connect");
  app.add_option("--algorithm", algorithm, "rt (Whitted ray tracing) or pt (path tracing)")
      ->check(CLI::IsMember({"rt", "pt"}));
  app.add_option("--depth", p.depth, "Whitted branching depth D (default 5)")
      ->check(CLI::Range(0u, kMaxDepth));
  app.add_option("--spp", p.spp,
                 "samples per pixel (default 1; with --time-limit or --target-error, as many "
                 "as the budget takes: " +
                     std::to_string(kMaxSpp) + ")")
      ->check(CLI::Range(1u, kMaxSpp));
  app.add_option("--bounces", p.bounces, "path tracing scattering events B (default 5)")
      ->check(CLI::Range(0u, kMaxBounces));
  app.add_option("--roulette", roulette,
                 "how a path ends: throughput (default: it carries the albedo, and after a few "
                 "events it survives with its throughput), thesis (absorption is an event at "
                 "every hit, the thesis' estimator)")
      ->check(CLI::IsMember(names_of<Roulette>(kRouletteNames)));
  app.add_option("--range", p.range,
                 "display range of the window and PNG/BMP files: shown value is clamp(L/range)")
      ->check(kFinitePositive);
  app.add_option("--block", block, "block size WxH (default 32x32)");
  app.add_option("--seed", p.seed, "frame seed (same seed, same image)");
  app.add_option("--psm", psm,
                 "adaptive sampling: interval (default: pilot, then each pixel's Student-t "
                 "stop), snr or contrast (the same with the thesis' per-block minima), "
                 "halfbuffer (Cycles' noise threshold), off (exactly --spp per pixel); --spp is "
                 "the maximum when adaptive")
      ->check(CLI::IsMember(names_of<PilotMethod>(kPilotMethodNames)));
  app.add_option("--ci", p.confidence, "confidence level of the adaptive stop (default 0.9999)")
      ->check(CLI::Range(0.5, 0.999999));
  app.add_option("--stop-range", p.stop_range,
                 "range the adaptive stop judges at (default 1024): its statistics see "
                 "clamp(L/stop-range), and interval/snr/contrast stop a pixel of n samples "
                 "once its confidence interval spans less than sqrt(n/spp) 8-bit sRGB levels "
                 "of that; "
                 "larger stops sooner. "
                 "The display's --range is not affected")
      ->check(kFinitePositive);
  app.add_option("--time-limit", p.time_limit,
                 "seconds per frame; each client returns what it has then (0 = none)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--target-error", p.target_error,
                 "the estimated RMSE a frame stops at (linear radiance; 0 = none): each pixel "
                 "stops once its estimated error meets its share of it, in place of --psm's own "
                 "test, at most --spp; with --time-limit, whichever comes first. Needs an "
                 "adaptive --psm")
      ->check(kFiniteNonNegative);
  app.add_option("-o,--output", command.outputs,
                 "output image(s): .exr (linear), .png, .bmp; %04d in the name numbers the "
                 "frames of a sequence");
  app.add_option("--max-failures", command.max_failures,
                 "refuse an address after N protocol failures from it (default 0: never)");
  app.add_option("--client-timeout", command.client_timeout,
                 "seconds a client that owes work may stay silent before it is dropped and its "
                 "blocks go to the others (default 30)")
      ->check(CLI::PositiveNumber);
  app.add_option("--keepalive", command.keepalive,
                 "seconds without traffic before TCP keepalive probes a client (every SECONDS/2, "
                 "3 probes), so a client whose host vanished is dropped even when idle (default "
                 "10; 0 = off)")
      ->check(CLI::Range(0, 86400));
  app.add_option("--path", command.camera_path,
                 "camera path file (t px py pz tx ty tz fov per line) to render as a sequence")
      ->check(CLI::ExistingFile);
  std::string mode = "frames";
  app.add_option("--mode", mode,
                 "with --path: frames (one per control point), animation (--fps frames per "
                 "second, Catmull-Rom), realtime (the camera at the wall-clock time)")
      ->check(CLI::IsMember({"frames", "animation", "realtime"}));
  app.add_option("--fps", command.fps, "frames per second of --mode animation (default 25)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--resume", command.resume, "skip frames whose output files already exist");
  std::string window = "1280x800";
  app.add_option("--screenshot", command.screenshot,
                 "display: save the whole window as PNG once the first refined frame is complete");
  app.add_option("--exit-after-frames", command.exit_after_frames,
                 "display: close after N refined frames (default 0: when the window closes)");
  app.add_option("--gui-script", command.gui_script,
                 "display: run the timed actions in FILE (docs/gui.md)")
      ->check(CLI::ExistingFile);
  app.add_option("--window", window, "display: window size WxH (default 1280x800)");
  try {
    app.parse(argc, argv);
    interpret_positionals(positionals, command);
    if (!size.empty() && !parse_size(size, p.width, p.height)) {
      throw CLI::ValidationError("--size", "'" + size + "' is not WxH");
    }
    if (!parse_size(block, p.block_width, p.block_height)) {
      throw CLI::ValidationError("--block", "'" + block + "' is not WxH");
    }
    if (std::max(p.width, p.height) > kMaxImageSide) {
      throw CLI::ValidationError("--size", "a side exceeds " + std::to_string(kMaxImageSide));
    }
    if (uint64_t{p.block_width} * p.block_height > kMaxBlockPixels) {
      throw CLI::ValidationError(
          "--block", "'" + block + "' exceeds " + std::to_string(kMaxBlockPixels) + " pixels");
    }
    if (port != 0) command.port = static_cast<uint16_t>(port);
    if (!parse_size(window, command.window_width, command.window_height)) {
      throw CLI::ValidationError("--window", "'" + window + "' is not WxH");
    }
    p.algorithm = algorithm == "pt" ? Algorithm::kPathTracing : Algorithm::kRayTracing;
    p.pilot = *pilot_method_from_name(psm);
    if (p.target_error > 0 && p.pilot == PilotMethod::kOff) {
      throw CLI::ValidationError("--target-error",
                                 "needs an adaptive --psm (--psm off takes exactly --spp)");
    }
    p.roulette = *value_named<Roulette>(kRouletteNames, roulette);
    // A time or an error to reach is the budget: one sample a pixel would
    // spend none of it, so unless --spp caps them pixels take what it allows.
    if ((p.time_limit > 0.0 || p.target_error > 0.0) && app.count("--spp") == 0) p.spp = kMaxSpp;
    if (command.token.empty()) {
      if (const char* token = std::getenv("DTRACER_TOKEN")) command.token = token;
    }
    command.mode = mode == "animation"  ? ServerCommand::Mode::kAnimation
                   : mode == "realtime" ? ServerCommand::Mode::kRealtime
                                        : ServerCommand::Mode::kFrames;
    if (command.headless && command.outputs.empty()) {
      throw CLI::ValidationError("-o", "--headless needs at least one output file");
    }
  } catch (const CLI::ParseError& error) {
    exit_code = app.exit(error);
    return std::nullopt;
  }
  return command;
}

}  // namespace dtracer
