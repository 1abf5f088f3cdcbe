#!/usr/bin/env bash
# The frame rate a link's rate allows an animation (issue #14: the server's
# per-frame cost must not hold a farm below 30 frames/s). The Whitted
# animation of docs/performance.md, 640x480, D = 5, 1 spp, rendered by K
# client nodes on the LAN of bench/farm/lan.sh, each node's link capped by
# tc tbf at RATE in both directions, frames written as BMP. Prints the
# server's own CPU time (its start-up, about 0.35 s, included) and the
# frames/s over the frames' own times (the server's "frame k (..) in T s"
# lines: shipping the scene is not in them).
#
#   sudo bench/farm/animation_link.sh [--build DIR] [--nodes K] [--rate RATE] [--fps F]
#
# Defaults: build/, K = 2, 100mbit, 10 frames per second of the path (41
# frames). Needs root (ip netns, tc) and sch_tbf; removes what it made on exit.
set -euo pipefail
cd "$(dirname "$0")/../.."

build=build
nodes=2
rate=100mbit
fps=10
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --nodes) nodes="$2"; shift 2 ;;
    --rate) rate="$2"; shift 2 ;;
    --fps) fps="$2"; shift 2 ;;
    *) echo "animation_link.sh: unknown argument $1 (see the header for usage)" >&2; exit 2 ;;
  esac
done
. bench/farm/lan.sh
lan_executables animation_link.sh "$build"
work=$(mktemp -d)
trap 'lan_down; rm -rf "$work"' EXIT
lan_up "$nodes"
for ((n = 0; n < nodes; n++)); do lan_cap "$n" "$rate"; done
printf '0 0 -6.5 2.2 0 0 0.7 40\n2 3 -5.5 2.2 0 0 0.7 40\n4 -3 -5.5 2.5 0 0 0.7 40\n' >"$work/path.txt"

log=$work/server.log
scene=scenes/whitted/whitted
ip netns exec "$LAN-s" /usr/bin/time -f "server CPU: %U s user %S s sys" "$server_exe" "$scene.3ds" "$scene.cfg" --headless --listen 0.0.0.0 \
  --port 7000 --clients "$nodes" --algorithm rt --depth 5 --spp 1 --psm off --size 640x480 \
  --path "$work/path.txt" --mode animation --fps "$fps" -o "$work/f_%04d.bmp" >"$log" 2>&1 &
server=$!
lan_wait_listening animation_link.sh "$server" "$log"
for ((n = 0; n < nodes; n++)); do
  ip netns exec "$LAN-n$n" "$client_exe" "$(lan_server "$n")" 7000 >"$work/client$n.log" 2>&1 &
done
wait "$server" || { echo "animation_link.sh: the server failed:" >&2; cat "$log" >&2; exit 1; }
grep "server CPU" "$log"
grep -o ") in [0-9.e+-]* s" "$log" | awk -v nodes="$nodes" -v rate="$rate" '
  { seconds += $3; frames++ }
  END { printf "%d node(s) at %s each: %d frames in %.2f s, %.2f frames/s\n", nodes, rate, frames, seconds, frames / seconds }'
