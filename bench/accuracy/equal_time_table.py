#!/usr/bin/env python3
"""docs/accuracy.md §2.7's table, from dtracer_accuracy's output directories:

    python3 bench/accuracy/equal_time_table.py OUT SCENE [SCENE ...]

OUT/SCENE holds accuracy_equal_time.csv (--study adaptive,equal-time) and
accuracy_fixed.csv, the one-thread fixed curve of powers of two that
bench/accuracy/time_limit.sh renders there. Per interval budget: the
adaptive frame, the fixed frame of equal CPU time and their ratios, and the
adaptive RMSE over the fixed curve at the same rays traced (log-log between
its points, as dtracer_accuracy's own interpolation): a mark that depends
neither on where one fixed frame's spp falls nor on the host's speed in the
hour each was rendered.
"""
import csv
import math
import os
import sys


def fixed_curve(path):
    """RMSE of the one-thread fixed frames as a function of the rays they traced."""
    points = sorted((float(r["rays"]), float(r["rmse"]))
                    for r in csv.DictReader(open(path)) if r["threads"] == "1")
    if len(points) < 2:
        sys.exit(f"{path}: needs two one-thread fixed frames or more")

    def at(rays):
        i = 1
        while i + 1 < len(points) and points[i][0] < rays:
            i += 1
        (x0, y0), (x1, y1) = points[i - 1], points[i]
        t = (math.log(rays) - math.log(x0)) / (math.log(x1) - math.log(x0))
        return math.exp(math.log(y0) + t * (math.log(y1) - math.log(y0)))

    return at


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, scenes = sys.argv[1], sys.argv[2:]
    print("| scene | `--spp` (max) | mean spp | CPU s | RMSE | fixed spp | its CPU s | its RMSE "
          "| **RMSE / fixed's, CPU matched** | at equal rays "
          "| against the curve of powers of two, equal rays |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for scene in scenes:
        curve = fixed_curve(os.path.join(out, scene, "accuracy_fixed.csv"))
        rows = [r for r in csv.DictReader(open(os.path.join(out, scene, "accuracy_equal_time.csv")))
                if r["method"] == "interval"]
        for r in sorted(rows, key=lambda r: int(r["max_spp"])):
            cpu, rmse = float(r["adaptive_cpu_s"]), float(r["adaptive_rmse"])
            print(f"| {scene} | {r['max_spp']} | {float(r['adaptive_avg_spp']):.1f} | {cpu:.2f} "
                  f"| {rmse:.5f} | {r['fixed_spp']} | {float(r['fixed_cpu_s']):.2f} "
                  f"| {float(r['fixed_rmse']):.5f} | **{float(r['ratio_at_cpu']):.3f}** "
                  f"| {float(r['ratio_at_rays']):.3f} "
                  f"| {rmse / curve(float(r['adaptive_rays'])):.3f} |")


if __name__ == "__main__":
    main()
