#!/usr/bin/env bash
# The frames' own error estimate against the true RMSE (docs/accuracy.md,
# "The error estimate"): dtracer_accuracy --study estimate on the shared
# scenes, fixed and interval sampling at 16, 64 and 256 spp and interval
# runs to two --target-error values, against an independent reference of
# REF_SPP samples (16 passes of other seeds, its own noise taken out), then
# one Markdown table of accuracy_estimate.csv.
#
#   bench/accuracy/estimate.sh [OUT_DIR]   (default out/estimate)
#
# Environment: BUILD (default build), SHARED (default ../shared), SIZE
# (default 160x120), REF_SPP (default 2048), THREADS (default 2), SCENES
# (default "cornell glossy cornell-mirror furnace"), TARGETS (default
# 0.02,0.01).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/estimate}
build=${BUILD:-build}
shared=${SHARED:-../shared}
size=${SIZE:-160x120}
ref_spp=${REF_SPP:-2048}
threads=${THREADS:-2}
scenes=${SCENES:-cornell glossy cornell-mirror furnace}
targets=${TARGETS:-0.02,0.01}

for scene in $scenes; do
  "$build/dtracer_accuracy" "$shared/scenes/$scene/$scene.3ds" "$shared/scenes/$scene/$scene.cfg" \
    --reference-spp "$ref_spp" --size "$size" --threads "$threads" --out "$out/$scene" \
    --study estimate --fixed-spp 16,64,256 --methods interval --max-spp 16,64,256 \
    --target-error "$targets" --no-plot
done

python3 - "$out" $scenes <<'EOF'
import csv, sys, os
out, scenes = sys.argv[1], sys.argv[2:]
print("| scene | sampling | spp (max) | target | mean spp | estimated RMSE | true RMSE | estimated / true | within 2 sigma | top 1 % |")
print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for scene in scenes:
    with open(os.path.join(out, scene, "accuracy_estimate.csv")) as f:
        rows = sorted(csv.DictReader(f), key=lambda r: (r["mode"] != "fixed", r["mode"],
                      float(r["target_error"]) > 0, -float(r["target_error"]), int(r["spp"])))
        for r in rows:
            target = r["target_error"] if float(r["target_error"]) > 0 else "—"
            print(f"| {scene} | {r['mode']} | {r['spp']} | {target} | {float(r['avg_spp']):.1f} | "
                  f"{float(r['estimated_rmse']):.5f} | {float(r['rmse']):.5f} | "
                  f"**{float(r['ratio']):.2f}** | {float(r['within_2sigma']):.3f} | "
                  f"{float(r['top1_ratio']):.2f} |")
EOF
