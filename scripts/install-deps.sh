#!/usr/bin/env bash
# Installs the Debian 12 packages dtracer builds, tests and runs with. Idempotent:
# packages already present are skipped, so a second run costs one dpkg query.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libembree-dev libboost-dev libboost-thread-dev libassimp-dev
  libopenimageio-dev openimageio-tools libglm-dev libglfw3-dev libimgui-dev
  libgtest-dev libbenchmark-dev libpcg-cpp-dev libcli11-dev
  xvfb xauth libgl1-mesa-dri
)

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
