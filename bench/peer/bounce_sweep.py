#!/usr/bin/env python3
"""Region means of dtracer against Mitsuba per bounce count (the conventions check at low B).

    python3 bench/peer/bounce_sweep.py [--scene cornell] [--spp 512] [--out out/bounce-sweep] 1 2

For each B: dtracer (one local client) and Mitsuba (one thread), two independent halves
of spp/2 each, then the Mitsuba/dtracer mean ratio per region with a 1-sigma error (the
regions of bench/peer/peer_compare.py). Exits 0 with a message when Mitsuba cannot be imported.
"""
import argparse
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import mitsuba_peer  # noqa: E402
import peer_compare as pc  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bounces", type=int, nargs="+")
    ap.add_argument("--scene", default="cornell")
    ap.add_argument("--spp", type=int, default=512)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bounce-sweep"))
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    args = ap.parse_args()
    args.out = os.path.abspath(args.out)
    dr, mi, error = mitsuba_peer.import_mitsuba("llvm_ad_rgb")
    if mi is None:
        print(f"bounce_sweep: skipped: Mitsuba 3 cannot be imported: {error}")
        return 0
    os.makedirs(args.out, exist_ok=True)
    scene = args.scene
    spec = pc.scene_table(".")[scene]
    exp = os.path.join(args.out, f"export-{scene}")
    subprocess.run([os.path.join(args.build, "dtracer_export"), f"scenes/{scene}/{scene}.3ds",
                    f"scenes/{scene}/{scene}.cfg", exp, "320", "240"], cwd=ROOT, check=True,
                   capture_output=True)
    labels, names = pc.regions(dr, mi, exp)
    half = args.spp // 2
    for B in args.bounces:
        pc.BOUNCES = B
        imgs = {}
        for h, seed in (("a", 7), ("b", 8)):
            d = os.path.join(args.out, f"{scene}-dt-B{B}-{h}.exr")
            m = os.path.join(args.out, f"{scene}-mi-B{B}-{h}.exr")
            if not os.path.exists(d):
                pc.dtracer(args.build, spec, args.out, d, half, seed, clients=1)
            if not os.path.exists(m):
                pc.mitsuba(exp, m, min(256, half), seed * 1000, "independent", passes=max(1, half // 256),
                           threads=1)
            imgs[h] = (pc.read_rgb(mi, d), pc.read_rgb(mi, m))
        stats = pc.region_stats(imgs["a"][0], imgs["b"][0], imgs["a"][1], imgs["b"][1], labels, names,
                                [("whole image", np.ones(labels.shape, bool))])
        print(f"{scene}, B = {B}, {args.spp} spp: Mitsuba/dtracer per region")
        for r in stats:
            ratio = ", ".join(f"{a:.4f} +- {b:.4f}" for a, b in zip(r["ratio"], r["ratio_se"]))
            print(f"  {r['region']:<28} {r['pixels']:6d} px  {ratio}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
