#!/usr/bin/env bash
# Renders every scene under scenes/ with Whitted (rt) and the path tracer (pt,
# fixed and adaptive) into DIR as EXR, plus the textured Sponza of the shared
# data when it is there (SHARED, default ../shared), or compares two such
# directories pixel for pixel. A refactoring must leave every image bit for bit the same:
#
#   scripts/render-regression.sh render before/     # with the old build
#   scripts/render-regression.sh render after/      # with the new build
#   scripts/render-regression.sh compare before/ after/
#
# BUILD (default build/) names the build directory whose server is used.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)

usage() {
  echo "usage: $0 render DIR | compare DIR_A DIR_B" >&2
  exit 2
}

render() {
  local out=$1 server=${BUILD:-$root/build}/dtracer_server
  mkdir -p "$out"
  for cfg in "$root"/scenes/*/*.cfg; do
    local dir name
    dir=$(dirname "$cfg")
    name=$(basename "$dir")
    local common=("$dir/$name.3ds" "$cfg" 160 120 --headless --local-clients 2 --seed 3)
    "$server" "${common[@]}" --algorithm rt --depth 5 --spp 2 --psm off -o "$out/$name-rt.exr" >/dev/null
    "$server" "${common[@]}" --algorithm pt --bounces 5 --spp 16 --psm off -o "$out/$name-pt.exr" >/dev/null
    "$server" "${common[@]}" --algorithm pt --bounces 5 --spp 64 -o "$out/$name-pt-adaptive.exr" >/dev/null
    echo "rendered $name"
  done
  local sponza=${SHARED:-$root/../shared}/real3ds/sponza-dabrovic/sponza.3ds
  if [ -f "$sponza" ]; then
    local common=("$sponza" 160 120 --headless --local-clients 2 --seed 3)
    "$server" "${common[@]}" --algorithm rt --depth 5 --spp 2 --psm off -o "$out/sponza-rt.exr" >/dev/null
    "$server" "${common[@]}" --algorithm pt --bounces 5 --spp 8 --psm off -o "$out/sponza-pt.exr" >/dev/null
    echo "rendered sponza (textured, from the shared data)"
  fi
}

# idiff -fail 0 -warn 0: any differing channel value (radiance or spp) fails.
compare() {
  local a=$1 b=$2 failed=0 count=0
  for image in "$a"/*.exr; do
    local name
    name=$(basename "$image")
    count=$((count + 1))
    if [ ! -f "$b/$name" ]; then
      echo "MISSING $b/$name"
      failed=1
    elif idiff -q -fail 0 -warn 0 "$image" "$b/$name" >/dev/null; then
      echo "same    $name"
    else
      echo "DIFFERS $name"
      failed=1
    fi
  done
  [ "$count" -gt 0 ] || { echo "no images in $a" >&2; exit 1; }
  [ "$failed" -eq 0 ] && echo "all $count images bit-identical" || exit 1
}

case "${1:-}" in
  render) [ $# -eq 2 ] || usage; render "$2" ;;
  compare) [ $# -eq 3 ] || usage; compare "$2" "$3" ;;
  *) usage ;;
esac
