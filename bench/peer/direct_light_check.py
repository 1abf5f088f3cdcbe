#!/usr/bin/env python3
"""Direct lighting (B = 1) of the Cornell box against its closed form, for both renderers.

    python3 bench/peer/direct_light_check.py [--spp 512] [--out out/direct-check] [--build build]

On a wall point that sees the whole light (walls above the blocks' tops: every segment
to the light stays above z = 330), the B = 1 radiance is exact by Lambert's polygon
formula: L = kd/pi * L_e * sum over light triangles of 1/2 sum_i Theta_i (n . gamma_i).
The script renders cornell at B = 1 with dtracer (one local client) and Mitsuba (via
bench/peer/mitsuba_peer.py on dtracer_export's output), takes the hit point and normal of
every pixel-centre ray, and prints each renderer's mean over the closed form: per wall,
and for the back wall in 50 mm height bands, with the cosine at the light.
Exits 0 with a message when Mitsuba cannot be imported.
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import mitsuba_peer  # noqa: E402
import peer_compare as pc  # noqa: E402


def read_ply_triangles(path):
    data = open(path, "rb").read()
    start = data.index(b"end_header\n") + len(b"end_header\n")
    nv = int(data.split(b"element vertex ")[1].split(b"\n")[0])
    return np.frombuffer(data[start:start + 12 * nv], np.float32).reshape(-1, 3, 3).astype(np.float64)


def lambert(tris, P, N):
    """Irradiance / L_e at points P with normals N from triangles fully above their horizon."""
    total = np.zeros(len(P))
    for t in tris:
        s = np.zeros(len(P))
        u = [t[i][None, :] - P for i in range(3)]
        u = [a / np.linalg.norm(a, axis=1, keepdims=True) for a in u]
        for i in range(3):
            a, b = u[i], u[(i + 1) % 3]
            theta = np.arccos(np.clip(np.sum(a * b, 1), -1, 1))
            g = np.cross(a, b)
            g /= np.linalg.norm(g, axis=1, keepdims=True)
            s += theta * np.sum(N * g, 1)
        total += np.abs(s) / 2
    return total


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spp", type=int, default=512)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "direct-check"))
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    args = ap.parse_args()
    args.out = os.path.abspath(args.out)
    dr, mi, error = mitsuba_peer.import_mitsuba("llvm_ad_rgb")
    if mi is None:
        print(f"direct_light_check: skipped: Mitsuba 3 cannot be imported: {error}")
        return 0
    os.makedirs(args.out, exist_ok=True)
    exp = os.path.join(args.out, "export-cornell")
    subprocess.run([os.path.join(args.build, "dtracer_export"), "scenes/cornell/cornell.3ds",
                    "scenes/cornell/cornell.cfg", exp, "320", "240"], cwd=ROOT, check=True,
                   capture_output=True)
    pc.BOUNCES = 1
    cornell = pc.scene_table(".")["cornell"]
    dpath, mpath = os.path.join(args.out, "dtracer-B1.exr"), os.path.join(args.out, "mitsuba-B1.exr")
    if not os.path.exists(dpath):
        pc.dtracer(args.build, cornell, args.out, dpath, args.spp, 7, clients=1)
    if not os.path.exists(mpath):
        pc.mitsuba(exp, mpath, min(256, args.spp), 7000, "independent", passes=max(1, args.spp // 256),
                   threads=1)
    dt = pc.read_rgb(mi, dpath).reshape(-1, 3)
    mt = pc.read_rgb(mi, mpath).reshape(-1, 3)

    desc = json.load(open(os.path.join(exp, "scene.json")))
    light = [m for m in desc["meshes"] if "radiance" in m][0]
    tris, Le = read_ply_triangles(os.path.join(exp, light["file"])), np.array(light["radiance"])
    kd = {m["name"]: np.array(m["kd"]) for m in desc["materials"]}
    d = mitsuba_peer.scene_dict(mi, exp, 1, 1)
    for k in [k for k in d if k.startswith("mesh")]:
        d[k]["bsdf"] = {"type": "diffuse", "reflectance": pc.rgb_value(int(k[4:]) / 1000)}
    scene = mi.load_dict(d)
    W, H = desc["width"], desc["height"]
    x, y = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    ray, _ = scene.sensors()[0].sample_ray(
        0.0, 0.5, mi.Point2f(mi.Float((x / W).ravel()), mi.Float((y / H).ravel())), mi.Point2f(0.5))
    si = scene.ray_intersect(ray)
    P, N, valid = np.array(si.p).T, np.array(si.n).T, np.array(si.is_valid())
    labels, names = pc.regions(dr, mi, exp)
    labels = labels.ravel()
    centre = tris.reshape(-1, 3).mean(0)

    def report(title, name, sel):
        sel = sel & valid & (labels == names.index(name))
        exact = (kd[name.split()[0]][None, :] * Le[None, :] / np.pi) * lambert(tris, P[sel], N[sel])[:, None]
        v = centre[None, :] - P[sel]
        cos_light = np.mean(v[:, 2] / np.linalg.norm(v, axis=1))
        print(f"{title:<34} {sel.sum():6d} px  cos at light {cos_light:.3f}  "
              f"dtracer/exact {dt[sel].mean(0)[0] / exact.mean(0)[0]:.4f}  "
              f"Mitsuba/exact {mt[sel].mean(0)[0] / exact.mean(0)[0]:.4f}")

    print(f"cornell, B = 1, {args.spp} spp, unoccluded wall points (z > 340 mm); red channel ratios")
    report("back wall, z > 340", "white n=+Y", (P[:, 2] > 340) & (P[:, 1] < -550))
    report("red wall, z > 340", "red n=-X", P[:, 2] > 340)
    report("green wall, z > 340", "green n=+X", P[:, 2] > 340)
    for z0 in range(350, 550, 50):
        report(f"back wall, z {z0}..{z0 + 50}", "white n=+Y",
               (P[:, 2] >= z0) & (P[:, 2] < z0 + 50) & (P[:, 1] < -550))
    return 0


if __name__ == "__main__":
    sys.exit(main())
