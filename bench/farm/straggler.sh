#!/usr/bin/env bash
# A straggler on a slow link: the frame time of K fast clients alone, then of
# the same K plus one client behind a capped link. The slow client lives in a
# network namespace joined to this one by a veth pair with a token bucket
# (tc tbf) on both ends, so both its directions run at RATE; the fast
# clients and the server share this namespace. Each frame is timed by the
# server itself (its "frame 0 (1/1) in T s" line: from the frame's start,
# every client ready, to its last block).
#
#   sudo bench/farm/straggler.sh [--build DIR] [--fast K] [--rate RATE] [--runs N] \
#        [--scene scenes/NAME/NAME] [--size WxH] [-- server options...]
#
# Prints a markdown table: per farm the median and every run, the two farms
# taking turns.
# Needs root (ip netns, tc) and sch_tbf. Removes what it made on exit.
set -euo pipefail

build=build
fast=2
rate=1mbit
runs=3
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

if [[ $EUID -ne 0 ]]; then
  echo "straggler.sh: needs root for ip netns and tc" >&2
  exit 2
fi
for exe in "$build/dtracer_server" "$build/dtracer_client"; do
  [[ -x "$exe" ]] || { echo "straggler.sh: no $exe (build it, or pass --build DIR)" >&2; exit 2; }
done

# Names and addresses of our own, so that nothing else's namespace is touched.
ns=dtrbench$$
host_if=dtrb$$h
slow_if=dtrb$$s
host_ip=10.231.7.1
slow_ip=10.231.7.2
work=$(mktemp -d)
cleanup() {
  ip link del "$host_if" 2>/dev/null || true
  ip netns del "$ns" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

ip netns add "$ns"
ip link add "$host_if" type veth peer name "$slow_if"
ip link set "$slow_if" netns "$ns"
ip addr add "$host_ip/24" dev "$host_if"
ip link set "$host_if" up
ip -n "$ns" addr add "$slow_ip/24" dev "$slow_if"
ip -n "$ns" link set "$slow_if" up
ip -n "$ns" link set lo up
# RATE each way; a bucket of 8 KB (a few packets), at most 200 ms queued.
tc qdisc add dev "$host_if" root tbf rate "$rate" burst 8kb latency 200ms
tc -n "$ns" qdisc add dev "$slow_if" root tbf rate "$rate" burst 8kb latency 200ms

width=${size%x*}
height=${size#*x}
port=$((20000 + $$ % 20000))

# One frame with `fast` clients here and `slow` (0 or 1) behind the link; prints its seconds.
frame_seconds() {
  local slow=$1 log="$work/server.log"
  port=$((port + 1))
  timeout 600 "$build/dtracer_server" "$scene.3ds" "$scene.cfg" "$width" "$height" --headless \
    --listen "$host_ip" --port "$port" --clients $((fast + slow)) -o "$work/frame.exr" \
    "${server_options[@]}" 2>"$log" &
  local server=$!
  # --retry: a client started before the server listens waits for it.
  local clients=()
  for _ in $(seq "$fast"); do
    "$build/dtracer_client" --retry "$host_ip" "$port" 2>/dev/null &
    clients+=($!)
  done
  if [[ $slow -eq 1 ]]; then
    ip netns exec "$ns" "$build/dtracer_client" --retry "$host_ip" "$port" 2>/dev/null &
    clients+=($!)
  fi
  wait "$server" || echo "straggler.sh: the server failed; its log: $(cat "$log")" >&2
  wait "${clients[@]}" 2>/dev/null || true
  sed -n 's/.*frame 0 (1\/1) in \([0-9.e+-]*\) s.*/\1/p' "$log"
}

median() { printf '%s\n' "$@" | sort -g | sed -n "$((($# + 1) / 2))p"; }

# The two farms take turns, so that a change in the machine's load hits both.
alone=() with_slow=()
for _ in $(seq "$runs"); do
  alone+=("$(frame_seconds 0)")
  with_slow+=("$(frame_seconds 1)")
done
echo "| clients | median frame (s) | runs (s) |"
echo "| --- | ---: | --- |"
printf '| %s | %.3f | %s|\n' "$fast fast" "$(median "${alone[@]}")" "$(printf '%.3f ' "${alone[@]}")"
printf '| %s | %.3f | %s|\n' "$fast fast + 1 on $rate" "$(median "${with_slow[@]}")" \
  "$(printf '%.3f ' "${with_slow[@]}")"
