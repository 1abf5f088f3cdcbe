#!/usr/bin/env python3
"""How much any adaptive allocation could gain on a scene, from fixed renders.

    python3 bench/accuracy/allocation_bound.py DIR [--minima MINIMA.csv] [--tile T] [--alpha A]
                                      [--spp N ...] [--max S]

DIR is a dtracer_accuracy --out directory whose fixed study holds 64, 128
and 256 spp (maps/fixed-N-err.npy, the per-pixel |dRGB|). Per tile of TxT
pixels the squared error is modelled as c n^-alpha, with c fitted from the
three renders (alpha is the fixed curve's slope, doubled). For an average of
N samples per pixel the allocation of least total squared error is
n proportional to c^(1/(1+alpha)) (Lagrange), clipped to [max/16, max]; with
--minima (a dtracer_accuracy maps/*-minima.csv of 32x32 blocks) every tile
also keeps at least its block's eq. 4.4 minimum. Printed: that optimum's
RMSE over uniform sampling's at the same N, and the minima alone (every
pixel at its block's minimum) over uniform at their own mean. It is an
oracle: it knows c exactly, so real stopping rules do worse; per-tile c from
one render per spp is noisy, so small tiles flatter it.
"""
import argparse
import csv
import os

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--minima")
    ap.add_argument("--tile", type=int, default=2)
    ap.add_argument("--alpha", type=float, default=1.36)
    ap.add_argument("--spp", type=float, nargs="+", default=[60, 90, 120])
    ap.add_argument("--max", type=float, default=256)
    a = ap.parse_args()
    err = {n: np.load(os.path.join(a.dir, "maps", f"fixed-{n}-err.npy")).astype(float) ** 2
           for n in (64, 128, 256)}
    h, w = err[256].shape
    t = a.tile

    def tile(x):
        return x[: h // t * t, : w // t * t].reshape(h // t, t, w // t, t).mean(axis=(1, 3))

    c = sum(tile(err[n]) * n ** a.alpha for n in err) / len(err)
    floor = np.zeros_like(c)
    if a.minima:
        full = np.zeros((h, w))
        bw = (w + 31) // 32
        for row in csv.DictReader(open(a.minima)):
            by, bx = divmod(int(row["block"]), bw)
            full[by * 32:(by + 1) * 32, bx * 32:(bx + 1) * 32] = float(row["minimum"]) * a.max / 256
        floor = tile(full)
        m = floor.mean()
        print(f"minima alone (mean {m:.1f} spp) / uniform at {m:.1f}: "
              f"{np.sqrt((c * floor ** -a.alpha).mean() / (c * m ** -a.alpha).mean()):.3f}")
    for n_avg in a.spp:
        def alloc(lam):
            n = np.maximum((c / lam) ** (1 / (1 + a.alpha)), floor)
            return np.clip(n, a.max / 16, a.max)
        lo, hi = 1e-30, 1e10
        for _ in range(300):
            lam = np.sqrt(lo * hi)
            if alloc(lam).mean() > n_avg:
                lo = lam
            else:
                hi = lam
        n = alloc(lam)
        if abs(n.mean() - n_avg) > 1:
            print(f"N {n_avg:g}: not reachable (the floor alone is {alloc(1e10).mean():.1f})")
            continue
        ratio = np.sqrt((c * n ** -a.alpha).mean() / (c * n_avg ** -a.alpha).mean())
        print(f"N {n_avg:g}: optimum / uniform RMSE {ratio:.3f}")


if __name__ == "__main__":
    main()
