#!/usr/bin/env python3
"""Region means of dtracer against Mitsuba per bounce count (the conventions check at low B).

    python3 bench/peer/bounce_sweep.py [--scene cornell] [--spp 512] [--sampler independent]
                                       [--integrator path|dtpath] [--out out/bounce-sweep] 1 2

For each B: dtracer (two local clients) and Mitsuba (two threads), two independent halves
of spp/2 each, then the Mitsuba/dtracer mean ratio per region with a 1-sigma error (the
regions of bench/peer/peer_compare.py). --scene takes peer_compare's scene names (cornell,
sponza, sponza-untextured, koupelna, ...). Mitsuba's sampler and integrator are options:
at B = 1 `--integrator path` against `dtpath` on sponza shows what the ray offsets alone
change. Exits 0 with a message when Mitsuba cannot be imported.
"""
import argparse
import os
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
    ap.add_argument("--sampler", default="independent", choices=mitsuba_peer.SAMPLERS)
    ap.add_argument("--integrator", default="path", choices=("path", "dtpath"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bounce-sweep"))
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--shared", default=os.environ.get("SHARED", os.path.join(ROOT, "..", "shared")))
    args = ap.parse_args()
    args.out, args.build = os.path.abspath(args.out), os.path.abspath(args.build)
    dr, mi, error = mitsuba_peer.import_mitsuba("llvm_ad_rgb")
    if mi is None:
        print(f"bounce_sweep: skipped: Mitsuba 3 cannot be imported: {error}")
        return 0
    os.makedirs(args.out, exist_ok=True)
    scene = pc.scene_table(args.shared)[args.scene]
    exp = pc.export(args.build, scene, args.out)
    labels, names = pc.regions(dr, mi, exp)
    half = args.spp // 2
    pass_spp = min(256, half)
    for B in args.bounces:
        pc.BOUNCES = B
        imgs = {}
        for h, seed in (("a", 7), ("b", 8)):
            d = os.path.join(args.out, f"{scene.name}-dt-B{B}-{half}-{h}.exr")
            m = os.path.join(args.out, f"{scene.name}-mi-{args.integrator}-{args.sampler}-B{B}-{half}-{h}.exr")
            if not os.path.exists(d):
                pc.dtracer(args.build, scene, args.out, d, half, seed, clients=2)
            if not os.path.exists(m):
                pc.mitsuba(exp, m, pass_spp, seed * 10**6, args.sampler, passes=max(1, half // pass_spp),
                           threads=2, integrator=args.integrator)
            imgs[h] = (pc.read_rgb(mi, d), pc.read_rgb(mi, m))
        stats = pc.region_stats(imgs["a"][0], imgs["b"][0], imgs["a"][1], imgs["b"][1], labels, names,
                                [("whole image", np.ones(labels.shape, bool))])
        print(f"{scene.name}, B = {B}, {args.spp} spp each, Mitsuba `{args.integrator}` with `{args.sampler}`:"
              " Mitsuba/dtracer per region (luminance)")
        for r in stats:
            lum = r["luminance"]
            print(f"  {r['region']:<36} {r['pixels']:6d} px  {lum['ratio']:.4f} +- {lum['ratio_se']:.4f}"
                  f"  z {lum['z']:+.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
