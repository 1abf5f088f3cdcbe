#!/usr/bin/env bash
# Installs what is needed, builds, and renders the Whitted demo with two local
# client processes that receive the scene over TCP: out/whitted.png + .exr.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
mkdir -p out
./build/dtracer_server scenes/whitted/whitted.3ds scenes/whitted/whitted.cfg 640 480 \
  --headless --local-clients 2 --depth 5 --spp 4 -o out/whitted.png -o out/whitted.exr
