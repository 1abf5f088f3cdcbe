#!/usr/bin/env bash
# What one client on a slow link costs a frame: a default (adaptive) frame
# rendered by 3 clients on unlimited links, then by the same 3 plus a fourth
# whose link tc tbf caps at 1 Mbit/s, on the LAN of network namespaces of
# bench/farm/lan.sh (the one tests/lan/ builds).
# The frame time is the server's own ("frame 0 ... in X s"): shipping the
# scene is not in it (the server waits until every client holds the scene).
#
#   bench/farm/straggler.sh [RUNS]       # root, iproute2; build/dtracer_{server,client}
#   FRAME="--algorithm pt --spp 64" RATE=2mbit bench/farm/straggler.sh 5
#
# Prints each run's frame time, the median of each set-up and their ratio.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-3}
rate=${RATE:-1mbit}
read -r -a frame <<<"${FRAME:---size 640x480}"
scene=(scenes/whitted/whitted.3ds scenes/whitted/whitted.cfg)
server_exe=$PWD/build/dtracer_server
client_exe=$PWD/build/dtracer_client
for exe in "$server_exe" "$client_exe"; do
  [ -x "$exe" ] || { echo "straggler.sh: no $exe (scripts/build.sh first)" >&2; exit 1; }
done
[ "$(id -u)" -eq 0 ] || { echo "straggler.sh: network namespaces need root" >&2; exit 1; }

. bench/farm/lan.sh
work=$(mktemp -d)
trap 'lan_down; rm -rf "$work"' EXIT
lan_up 4
lan_cap 3 "$rate"  # the straggler

# One frame with clients on nodes 0..K-1; prints the server's frame seconds.
frame_seconds() {
  local clients=$1 log=$work/server.log
  ip netns exec "$LAN-s" "$server_exe" "${scene[@]}" "${frame[@]}" --headless \
    --listen 0.0.0.0 --port 7000 --clients "$clients" -o "$work/frame.exr" >"$log" 2>&1 &
  local server=$!
  local pids=()
  for ((n = 0; n < clients; n++)); do
    ip netns exec "$LAN-n$n" "$client_exe" --retry "$(lan_server "$n")" 7000 \
      >"$work/client$n.log" 2>&1 &
    pids+=($!)
  done
  if ! wait "$server"; then
    echo "straggler.sh: the server failed:" >&2
    cat "$log" >&2
    exit 1
  fi
  wait "${pids[@]}"
  sed -n 's/.*frame 0 (1\/1) in \([0-9.e+-]*\) s.*/\1/p' "$log"
}

median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

echo "frame: whitted ${frame[*]}; straggler link: $rate; $runs run(s) each"
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
alone=() with=()
for ((r = 0; r < runs; r++)); do
  alone+=("$(frame_seconds 3)")
  with+=("$(frame_seconds 4)")
  echo "run $((r + 1)): 3 fast clients ${alone[-1]} s; 3 fast + 1 on $rate ${with[-1]} s"
done
a=$(printf '%s\n' "${alone[@]}" | median)
w=$(printf '%s\n' "${with[@]}" | median)
echo "median: 3 fast clients $a s; with the straggler $w s; slowdown $(awk -v a="$a" -v w="$w" 'BEGIN {printf "%.2f", w / a}')x"
