#!/bin/bash
# The Whitted animation of issue #14 (640x480, D = 5, 1 spp, 101 BMP frames,
# local clients), once per build given, alternated, --runs times: one line a
# run with the wall time, frames/s, CPU a frame (user + system of the server
# and its clients over the frames), the mean and median of the server's
# "frame k in T s" (start-up left out), and, where perf can count them, the
# run's context switches and the clients' idle: the time their samples
# (perf record, 2 kHz) skip past start-up, in gaps of 0.8 ms or more.
#
#   bench/speed/whitted_animation.sh [--clients K] [--runs N] [--idle] BUILD...
set -euo pipefail
cd "$(dirname "$0")/../.."

clients=2 runs=3 idle=0 builds=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --clients) clients=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --idle) idle=1; shift ;;
    -h | --help) sed -n '2,10p' "$0"; exit 0 ;;
    *) builds+=("$1"); shift ;;
  esac
done
[[ ${#builds[@]} -gt 0 ]] || { echo "whitted_animation.sh: name a build directory" >&2; exit 2; }
for build in "${builds[@]}"; do
  [[ -x $build/dtracer_server ]] || { echo "whitted_animation.sh: no $build/dtracer_server" >&2; exit 2; }
done
[[ -x /usr/bin/time ]] || { echo "whitted_animation.sh: needs GNU time (apt-get install time)" >&2; exit 2; }
has_perf=0
perf stat -e context-switches -- true > /dev/null 2>&1 && has_perf=1

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '0 0 -6.5 2.2 0 0 0.7 40\n2 3 -5.5 2.2 0 0 0.7 40\n4 -3 -5.5 2.5 0 0 0.7 40\n' > "$work/path.txt"

one_run() {
  local build=$1 log=$work/log
  local command=("$build/dtracer_server" --headless --local-clients "$clients" --algorithm rt
    --depth 5 --spp 1 --psm off --size 640x480 --path "$work/path.txt" --mode animation --fps 25
    scenes/whitted/whitted.3ds scenes/whitted/whitted.cfg -o "$work/f_%04d.bmp")
  local switches=-
  if [[ $has_perf == 1 ]]; then
    perf stat -x, -e context-switches -a -o "$work/stat" -- \
      /usr/bin/time -f "TIME %e %U %S" "${command[@]}" > /dev/null 2> "$log"
    switches=$(grep context-switches "$work/stat" | cut -d, -f1)
  else
    /usr/bin/time -f "TIME %e %U %S" "${command[@]}" > /dev/null 2> "$log"
  fi
  local gaps=-
  if [[ $idle == 1 && $has_perf == 1 ]]; then
    perf record -q -e cpu-clock -F 2000 -a -o "$work/rec" -- "${command[@]}" > /dev/null 2>&1
    gaps=$(perf script -i "$work/rec" -F comm,tid,time --time 20%-100% 2> /dev/null |
      awk '$1 == "dtracer_client" { tid = $2; t = $3 + 0
             if (last[tid] > 0 && t - last[tid] > 0.0008) s += t - last[tid]; last[tid] = t }
           END { printf "%.0f ms", s * 1000 }')
  fi
  python3 - "$log" "$build" "$switches" "$gaps" <<'EOF'
import re, statistics, sys
log, build, switches, gaps = sys.argv[1:]
frames, wall, user, system = [], 0.0, 0.0, 0.0
for line in open(log):
    if line.startswith("TIME"):
        wall, user, system = map(float, line.split()[1:])
    found = re.search(r" in ([0-9.e-]+) s,", line)
    if found:
        frames.append(float(found.group(1)) * 1000)
n = len(frames)
print(f"{build}: {wall:.2f} s, {n / wall:.1f} frames/s, CPU {(user + system) * 1000 / n:.0f} ms a frame "
      f"(system {system:.2f} s), frame mean {statistics.mean(frames):.1f} ms, "
      f"median {statistics.median(frames):.1f} ms, context switches {switches}, clients idle {gaps}")
EOF
}

for ((run = 0; run < runs; ++run)); do
  for build in "${builds[@]}"; do one_run "$build"; done
done
