// dtracer_client HOST PORT: a single-threaded compute client.
#include <cstdlib>
#include <iostream>

#include <CLI/CLI.hpp>

#include "client/net/render_client.h"

int main(int argc, char** argv) {
  dtracer::ClientOptions options;
  CLI::App app{
      "dtracer compute client: connects to a dtracer_server, receives the scene and renders "
      "the image blocks of its rank until the server says QUIT.\n"
      "Usage: dtracer_client HOST PORT [--token T]"};
  app.add_option("host", options.host, "server address")->required();
  app.add_option("port", options.port, "server port")->required()->check(CLI::Range(1, 65535));
  app.add_option("--token", options.token, "shared token (default: $DTRACER_TOKEN)");
  CLI11_PARSE(app, argc, argv);
  if (options.token.empty()) {
    if (const char* token = std::getenv("DTRACER_TOKEN")) options.token = token;
  }
  return dtracer::run_client(options, std::cerr);
}
