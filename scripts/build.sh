#!/usr/bin/env bash
# Configures and builds dtracer (Release) into build/.
#   scripts/build.sh          # everything: server, client, tests, benchmarks
#   scripts/build.sh client   # a compute node: dtracer_client only (install-deps.sh client)
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-all}" in
  client) options=(-DDTRACER_SERVER=OFF) ;;
  all) options=() ;;
  *) echo "usage: $0 [client|all]" >&2; exit 2 ;;
esac
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "${options[@]}" >/dev/null
cmake --build build -j "$(nproc)"
