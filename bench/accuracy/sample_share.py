#!/usr/bin/env python3
"""Where a frame's samples went, against where its error is.

    python3 bench/accuracy/sample_share.py DIR RUN [RUN ...] [--top 0.01]

DIR is a dtracer_accuracy --out directory; RUN names a frame of its maps
(maps/RUN-spp.npy, maps/RUN-err.npy: the per-pixel sample count and
|dRGB| against the reference), e.g. time-limit-interval-30s-t1. Printed per
run: the mean and largest count, and the share of all samples and of the
frame's squared error held by the pixels with the most samples (the top
fraction --top of them). An allocation that spent where a sample cuts the
error most would not give a few pixels many samples for little error.
"""
import argparse
import os

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--top", type=float, default=0.01)
    a = ap.parse_args()
    for run in a.runs:
        spp = np.load(os.path.join(a.dir, "maps", f"{run}-spp.npy")).astype(float).ravel()
        err = np.load(os.path.join(a.dir, "maps", f"{run}-err.npy")).astype(float).ravel() ** 2
        busiest = np.argsort(-spp, kind="stable")[: max(1, int(len(spp) * a.top))]
        print(f"{run}: mean {spp.mean():.1f} spp, most {spp.max():.0f}; the {100 * a.top:g} % of "
              f"pixels with the most samples take {spp[busiest].sum() / spp.sum():.3f} of them "
              f"and hold {err[busiest].sum() / err.sum():.3f} of the squared error")


if __name__ == "__main__":
    main()
