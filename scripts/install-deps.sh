#!/usr/bin/env bash
# Installs the Debian 12 packages one role of dtracer needs. Idempotent:
# packages already present are skipped, so a second run costs one dpkg query.
#
#   scripts/install-deps.sh client   # a compute node: builds and runs dtracer_client only
#   scripts/install-deps.sh server   # the display server and the tools (window, 3DS, images)
#   scripts/install-deps.sh          # everything: server, client, tests, benchmarks, Xvfb
set -euo pipefail

role=${1:-all}
client=(
  build-essential cmake ninja-build pkg-config
  libembree-dev libboost-dev libboost-thread-dev libglm-dev libpcg-cpp-dev libcli11-dev
  libzstd-dev libssl-dev
  libhwy-dev
)
server=(
  "${client[@]}"
  libassimp-dev libopenimageio-dev openimageio-tools libglfw3-dev libimgui-dev
)
all=(
  "${server[@]}"
  libgtest-dev libbenchmark-dev liblz4-dev
  xvfb xauth libgl1-mesa-dri
  iproute2
)
case "$role" in
  client) packages=("${client[@]}") ;;
  server) packages=("${server[@]}") ;;
  all) packages=("${all[@]}") ;;
  *) echo "usage: $0 [client|server|all]" >&2; exit 2 ;;
esac

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
echo "installing: ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
