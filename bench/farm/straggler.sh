#!/usr/bin/env bash
# What one client behind a slow link costs a frame (issue #16: at most 20 %).
# K fast clients render a frame alone, then the same K plus one more whose
# link tc tbf caps at RATE in both directions, on the LAN of network
# namespaces of bench/farm/lan.sh (the one tests/lan/ builds: the server in
# a namespace of its own, each client node in its own, one veth link each).
# The two farms take turns, so that a change in the machine's load hits
# both. The frame time is the server's own line "frame 0 (1/1) in T s": from
# the frame's start, once all --clients hold the scene, to its last block;
# shipping the scene is not in it.
#
#   sudo bench/farm/straggler.sh [--build DIR] [--fast K] [--rate RATE] [--runs N] \
#        [--scene scenes/NAME/NAME] [--size WxH] [-- server options...]
#   sudo bench/farm/straggler.sh --runs 9 -- --algorithm pt --spp 16 --psm off
#
# Defaults: build/, K = the machine's cores, 1mbit, 5 runs, cornell at
# 640x480, the server's default frame. Prints the set-up, then a Markdown
# table: per farm the median and every run, and the median's slowdown.
# Needs root (ip netns, tc) and sch_tbf; removes what it made on exit.
set -euo pipefail
cd "$(dirname "$0")/../.."

build=build
fast=$(nproc)
rate=1mbit
runs=5
scene=scenes/cornell/cornell
size=640x480
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --fast) fast="$2"; shift 2 ;;
    --rate) rate="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --scene) scene="$2"; shift 2 ;;
    --size) size="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "straggler.sh: unknown argument $1 (see the header for usage)" >&2; exit 2 ;;
  esac
done
server_options=("$@")
. bench/farm/lan.sh
lan_executables straggler.sh "$build"
work=$(mktemp -d)
trap 'lan_down; rm -rf "$work"' EXIT
lan_up $((fast + 1))
lan_cap "$fast" "$rate"  # the straggler is the last node

# One frame with the fast clients and, if $1 is 1, the straggler; prints its seconds.
frame_seconds() {
  local slow=$1 log=$work/server.log
  local clients=$((fast + slow))
  : >"$log"  # before the server starts: the last run's "listening on" is gone
  ip netns exec "$LAN-s" "$server_exe" "$scene.3ds" "$scene.cfg" --size "$size" --headless \
    --listen 0.0.0.0 --port 7000 --clients "$clients" -o "$work/frame$slow.exr" \
    "${server_options[@]}" >"$log" 2>&1 &
  local server=$! pids=() n
  # Clients connect once it listens (the scene loads first): no --retry, so
  # none waits on for a server that is gone.
  lan_wait_listening straggler.sh "$server" "$log"
  for ((n = 0; n < clients; n++)); do
    ip netns exec "$LAN-n$n" "$client_exe" "$(lan_server "$n")" 7000 >"$work/client$n.log" 2>&1 &
    pids+=($!)
  done
  if ! wait "$server"; then
    echo "straggler.sh: the server failed:" >&2
    cat "$log" >&2
    exit 1
  fi
  # A straggler still sending blocks that backups made moot reads QUIT only
  # once its link has carried them; the frame is over, so it is not waited for.
  sleep 1
  kill "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
  sed -n 's/.*frame 0 (1\/1) in \([0-9.e+-]*\) s.*/\1/p' "$log"
}

median() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

echo "frame: $scene $size ${server_options[*]}; $fast fast client(s), the straggler on $rate; $runs run(s) each"
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; load average at the start: $(cut -d' ' -f1-3 /proc/loadavg)"
# The EXRs differ in their DateTime; oiiotool compares the pixels.
same_image() {
  command -v oiiotool >/dev/null || { identical="not compared (no oiiotool)"; return; }
  oiiotool --fail 0 --warn 0 --diff "$work/frame0.exr" "$work/frame1.exr" >/dev/null || identical=no
}
alone=() with=()
identical=yes
for ((r = 0; r < runs; r++)); do
  alone+=("$(frame_seconds 0)")
  with+=("$(frame_seconds 1)")
  [[ -n ${alone[-1]} && -n ${with[-1]} ]] || exit 1  # frame_seconds said why
  same_image
done
a=$(median "${alone[@]}")
w=$(median "${with[@]}")
echo "the two farms' images identical in every run: $identical"
echo
echo "| farm | median frame (s) | runs (s) |"
echo "| --- | ---: | --- |"
printf '| %s | %.3f | %s|\n' "$fast fast" "$a" "$(printf '%.3f ' "${alone[@]}")"
printf '| %s | %.3f | %s|\n' "$fast fast + 1 on $rate" "$w" "$(printf '%.3f ' "${with[@]}")"
awk -v a="$a" -v w="$w" 'BEGIN {printf "\nslowdown of the median: %+.0f %%\n", (w / a - 1) * 100}'
