#!/usr/bin/env bash
# Time-limited frames against fixed sampling at equal time (docs/accuracy.md
# §5), one command:
#
#   bench/accuracy/time_limit.sh [OUT]        # default out/time-limit
#
# Per scene (SCENES, default cornell glossy cornell-mirror; 320x240, B = 5):
# a 4096-spp reference (two threads) and the fixed curve (one thread, 4 to
# 1024 spp), both cached in OUT/SCENE; then dtracer_accuracy --study
# time-limit with the default sampling (interval, at most MAX_SPP samples a
# pixel: default 1048576, dtracer_server's under a time limit) and fixed
# sampling cut by the same clock, at LIMITS1 seconds with one client and
# LIMITS2 with two. The table compares each with fixed sampling run to its
# end at the same CPU time (the fixed curve, log-log between its points) and,
# beside it, at the same rays traced, which the host's drifting speed does
# not move (cut fixed / fixed at equal CPU, about 1 on a steady host, shows
# how far it drifted); last, against a fixed frame rendered with the same
# rays, at whatever spp that is (the curve's points are powers of two).
# BUILD (default build) holds dtracer_accuracy.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/time-limit}
build=${BUILD:-build}
scenes=${SCENES:-cornell glossy cornell-mirror}
limits1=${LIMITS1:-1,3,10,30,60}
limits2=${LIMITS2:-1,3,10,30}
max_spp=${MAX_SPP:-1048576}

for s in $scenes; do
  d=$out/$s
  mkdir -p "$d"
  acc() {
    "$build/dtracer_accuracy" "scenes/$s/$s.3ds" "scenes/$s/$s.cfg" --reference-spp 4096 \
      --size 320x240 --out "$d" --no-plot "$@"
  }
  if ! compgen -G "$d/reference-*-variance.exr" >/dev/null; then
    acc --threads 2 --study fixed --fixed-spp 1
  fi
  # (a curve cached before its rays were counted, the last column, is run again)
  if ! grep -Eq "^$s,[0-9]+,[0-9]+,1,[0-9]+,1024,.*,[0-9]+$" "$d/accuracy_fixed.csv" 2>/dev/null; then
    acc --threads 1 --study fixed --fixed-spp 4,8,16,32,64,128,256,512,1024
  fi
  acc --threads 1 --study time-limit --methods interval --max-spp "$max_spp" --time-limits "$limits1"
  acc --threads 2 --study time-limit --methods interval --max-spp "$max_spp" --time-limits "$limits2"
done

python3 - "$out" $scenes <<'EOF'
import csv, os, sys
out, scenes = sys.argv[1], sys.argv[2:]
print("| scene | clients | limit s | wall s | CPU s | interval spp (min..max) | interval RMSE "
      "| cut fixed RMSE | fixed RMSE at equal CPU | **interval / fixed** | cut fixed / fixed "
      "| interval / fixed, equal rays | interval / a fixed frame of equal rays (its spp) |")
print("|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|")
for s in scenes:
    rows = list(csv.DictReader(open(os.path.join(out, s, "accuracy_time_limit.csv"))))
    runs = {(r["threads"], float(r["time_limit"]), r["mode"]): r for r in rows}
    for (threads, limit, mode) in sorted(runs, key=lambda k: (int(k[0]), k[1])):
        if mode != "interval" or (threads, limit, "off") not in runs:
            continue
        a, f = runs[(threads, limit, mode)], runs[(threads, limit, "off")]
        print(f"| {s} | {threads} | {limit:g} | {float(a['wall_s']):.2f} | {float(a['cpu_s']):.2f} "
              f"| {float(a['avg_spp']):.1f} ({a['min_spp']}..{a['max_spp_taken']}) "
              f"| {float(a['rmse']):.5f} | {float(f['rmse']):.5f} | {float(a['fixed_rmse_at_cpu']):.5f} "
              f"| **{float(a['ratio_at_cpu']):.3f}** | {float(f['ratio_at_cpu']):.3f} "
              f"| {float(a.get('ratio_at_rays') or 'nan'):.3f} "
              f"| {float(a.get('ratio_to_frame') or 'nan'):.3f} ({a.get('frame_fixed_spp') or '-'}) |")
EOF
