#!/usr/bin/env python3
"""dtracer against Mitsuba 3 at its best sampler: error per CPU second, in one run.

    python3 bench/peer/peer_compare.py                # the whole comparison (docs/mitsuba-comparison.md)
    python3 bench/peer/peer_compare.py --scenes glossy --spp 64 --runs 2   # a part of it
    python3 bench/peer/peer_compare.py --table        # the tables of OUT/results.json again

Scenes at 320x240, B = 5 (Mitsuba max_depth 6). For each scene:

  1. build/dtracer_export writes the scene as dtracer's client holds it (triangles,
     corner normals, UVs, decoded texels); bench/peer/mitsuba_peer.py renders that
     export, and refuses what it could not reproduce.
  2. References (untimed, cached in OUT/refs, --force-refs renders them again): two
     independent halves A and B per renderer (ref = (A+B)/2, its own per-pixel variance
     |A-B|^2/4): dtracer with --local-clients 2, Mitsuba with 2 threads, its independent
     sampler and the integrator that is timed (`path`; `dtpath` on the real models).
  3. Conventions check, Mitsuba's reference against dtracer's, per region (material group
     x flat/smooth x textured, walls and boxes also by face orientation; pixels whose
     centre ray and 4 neighbours hit the same region): z = difference of the means over
     its standard error from the halves. Pass: the whole image's mean luminance within
     --mean-tolerance, no region beyond 4 sigma in any channel, no more regions beyond 2
     sigma than noise gives 1 time in 100 (binomial, p = 0.05), and on a textured scene
     Mitsuba's kd x texel equal to dtracer's lookup. A scene that fails is not timed.
  4. Timed renders, one process at a time, each single-threaded, at every --spp with
     seeds 1..R (--runs; R = 3 at 64 spp, 2 at 256): dtracer as one client renders
     (build/dtracer_accuracy --threads 1, its render CPU seconds); Mitsuba (variant
     llvm_ad_rgb, one thread) with each of its samplers (--samplers), all from one loaded
     scene: ldsampler, multijitter, stratified, orthogonal (at the nearest square of a
     prime: 49 for 64, 289 for 256) and, at the lowest spp, independent. A
     configuration's first render compiles Dr.Jit's kernels: its image counts, its time
     does not. Mitsuba's integrator is the reference's (--timed-integrator changes it).
     The renderers alternate by seed, so that the machine's load drifts over both.
  5. MSE (eq. 6.1 squared: mean over pixels of |dRGB|^2, linear radiance) against
     dtracer's reference, minus that reference's own variance, mean over the seeds. Time:
     the least CPU seconds of the timed renders (their spread is reported).
     Efficiency = 1 / (MSE x CPU s). Mitsuba's best sampler: the highest efficiency.
  6. Fireflies (build/dtracer_fireflies: pixels above 10x their 3x3 median) in every
     timed image at the lowest spp.
Writes OUT/results.json and figures (tonemapped clamp(L/range) sRGB) into --images; the
Markdown tables go to stdout. Exits 0 with a message when Mitsuba cannot be imported,
1 when a conventions check fails.
"""
import argparse
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import mitsuba_peer  # noqa: E402

SIZE = (320, 240)
BOUNCES = 5
SCENES = ["cornell", "cornell-mirror", "furnace", "glossy", "sponza"]
SPPS = [64, 256]
RUNS = {64: 3, 256: 2}  # seeds per renderer and sampler at each spp (default for others: 2)
SAMPLERS = ["ldsampler", "multijitter", "stratified", "orthogonal"]  # Mitsuba's stratifying samplers
REF_SPP = 4096  # per renderer and scene, in two halves
REF_PASS_SPP = 256  # Mitsuba renders references in passes of at most this many spp
VARIANT = "llvm_ad_rgb"
RANGE = {}  # tonemap range per scene for the figures; default: 99.5th percentile of dtracer's ref


def log(*a):
    print(*a, file=sys.stderr, flush=True)


@dataclass
class Scene:
    name: str
    model: str            # relative to the repository root, or absolute
    config: str = None    # relative to the repository root, or None
    textured: bool = True  # False: loaded from a directory that holds the model only
    # Mitsuba's integrator, for the reference and the timed renders: `path`, or `dtpath`
    # (the same with dtracer's ray offsets, mitsuba_peer.define_dtpath) where Mitsuba's own
    # offsets move the image (the real models' sun shadows and smooth terminators): `path`
    # would converge to another image, and its bias would count as error.
    integrator: str = "path"


def scene_table(shared):
    table = {s: Scene(s, f"scenes/{s}/{s}.3ds", f"scenes/{s}/{s}.cfg")
             for s in ("cornell", "cornell-mirror", "furnace", "glossy")}
    table["sponza"] = Scene("sponza", os.path.join(shared, "real3ds/sponza-dabrovic/sponza.3ds"))
    table["koupelna"] = Scene("koupelna", os.path.join(shared, "real3ds/lightsprint/koupelna4.3DS"),
                              "docs/examples/koupelna-inside.cfg")
    for base in ("sponza", "koupelna"):
        s = table[base]
        s.integrator = "dtpath"
        table[f"{base}-untextured"] = Scene(f"{base}-untextured", s.model, s.config, False, "dtpath")
    return table


def model_path(scene, out):
    """The model path dtracer loads: an untextured scene's model is a symlink in a
    directory of its own, so the loader finds none of its maps (and says so)."""
    path = scene.model if os.path.isabs(scene.model) else os.path.join(ROOT, scene.model)
    if scene.textured:
        return path
    bare = os.path.join(os.path.abspath(out), f"model-{scene.name}")
    os.makedirs(bare, exist_ok=True)
    link = os.path.join(bare, os.path.basename(path))
    if not os.path.lexists(link):
        os.symlink(os.path.abspath(path), link)
    return link


def scene_args(scene, out):
    return [model_path(scene, out)] + ([scene.config] if scene.config else [])


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def machine_busy_s():
    """CPU seconds all processes have used since boot (/proc/stat, all cores)."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    idle = fields[3] + fields[4]  # idle + iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def timed(cmd, env=None):
    """Runs cmd; returns (completed process, wall s, its CPU s, the rest of the machine's
    CPU s while it ran, the 1-minute load average before it)."""
    load = os.getloadavg()[0]
    c0, b0, t0 = children_cpu(), machine_busy_s(), time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
    wall, cpu = time.perf_counter() - t0, children_cpu() - c0
    others = max(0.0, machine_busy_s() - b0 - cpu)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed (exit {p.returncode}):\n{p.stderr[-3000:]}")
    return p, wall, cpu, others, load


# ---------------------------------------------------------------- renders

def rel(path):
    return os.path.relpath(path, ROOT) if os.path.isabs(path) else path


def dtracer(build, scene, out_dir, out, spp, seed, clients=1):
    cmd = [os.path.join(build, "dtracer_server")] + scene_args(scene, out_dir) + [
        str(SIZE[0]), str(SIZE[1]), "--headless", "--local-clients", str(clients), "--algorithm", "pt",
        "--spp", str(spp), "--psm", "off", "--bounces", str(BOUNCES), "--seed", str(seed), "-o", out]
    p, wall, cpu, others, load = timed(cmd)
    m = re.search(r"\) in ([0-9.eE+-]+) s", p.stderr)
    return {"cmd": " ".join(rel(c) for c in cmd), "frame_s": float(m.group(1)), "process_wall_s": wall,
            "cpu_s": cpu, "others_cpu_s": others, "load_before": load}


def mitsuba(export_dir, out, spp, seed, sampler, passes=1, threads=1, integrator="path"):
    """One Mitsuba image of `passes` x spp samples (references, bounce_sweep)."""
    cmd = [sys.executable, os.path.join(HERE, "mitsuba_peer.py"), export_dir, out, "--spp", str(spp),
           "--passes", str(passes), "--bounces", str(BOUNCES), "--seed", str(seed), "--sampler", sampler,
           "--integrator", integrator, "--threads", str(threads), "--variant", VARIANT]
    home = tempfile.mkdtemp(prefix="drjit-home-")  # Dr.Jit's kernel cache (~/.drjit) stays out of HOME
    try:
        p, wall, cpu, others, load = timed(cmd, env=dict(os.environ, HOME=home))
    finally:
        shutil.rmtree(home, ignore_errors=True)
    res = json.loads([line for line in p.stdout.splitlines() if line.startswith("{")][-1])
    res["output"] = rel(res["output"])
    res.update({"cmd": " ".join(rel(c) for c in cmd[1:]), "process_cpu_s": cpu, "load_before": load,
                "others_cpu_s": others})
    return res


def export(build, scene, out):
    exp = os.path.join(out, f"export-{scene.name}")
    shutil.rmtree(exp, ignore_errors=True)
    cmd = [os.path.join(build, "dtracer_export")] + scene_args(scene, out) + [exp, str(SIZE[0]), str(SIZE[1])]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{p.stderr}")
    desc = json.load(open(os.path.join(exp, "scene.json")))
    if not scene.textured and desc["textures"]:
        raise RuntimeError(f"{scene.name}: the untextured copy still found {len(desc['textures'])} maps")
    return exp


def kernel_source():
    """What dtracer's images depend on: the git trees of core/ and client/ at HEAD, with
    "+modified" when the work tree changes them, or "unknown" outside git."""
    try:
        run = lambda *a: subprocess.run(["git", "-C", ROOT, *a], capture_output=True, text=True, check=True)
        trees = "+".join(t[:12] for t in run("rev-parse", "HEAD:core", "HEAD:client").stdout.split())
        dirty = subprocess.run(["git", "-C", ROOT, "diff", "--quiet", "HEAD", "--", "core", "client"]).returncode
        return trees + ("+modified" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def reference(build, scene, refs, exp, who, spp, force):
    """The reference halves a and b of spp / 2 samples each: reused from `refs` when they
    are there with that many, else rendered. Any unbiased estimator converges to the same
    image, so a dtracer reference from an earlier kernel stays valid as long as the
    conventions check passes against Mitsuba's; its kernel source is recorded."""
    paths, half = {}, spp // 2
    for h, seed, mi_seed in (("a", 100001, 10**6), ("b", 100002, 2 * 10**6)):
        path = os.path.join(refs, f"{scene.name}-{who}-ref-{h}.exr")
        meta_path = path + ".json"
        meta = json.load(open(meta_path)) if os.path.exists(meta_path) and os.path.exists(path) else None
        stale = meta is not None and (meta["spp"] != half or
                                      (who == "mi" and meta["run"].get("integrator") != scene.integrator))
        if force or meta is None or stale:
            if who == "dt":
                log(f"  dtracer reference {h}: {half} spp, 2 local clients")
                res = dtracer(build, scene, refs, path, half, seed, clients=2)
            else:
                # The independent sampler: its pixels are independent, as the check's
                # standard errors assume. Passes use seeds mi_seed + 0, 1, ...: the
                # halves never share one.
                pass_spp = min(REF_PASS_SPP, half)
                log(f"  Mitsuba reference {h}: {half} spp, 2 threads, {scene.integrator}, independent")
                res = mitsuba(exp, path, pass_spp, mi_seed, "independent", passes=half // pass_spp, threads=2,
                              integrator=scene.integrator)
            meta = {"spp": half, "run": res, "kernel_source": kernel_source()}
            json.dump(meta, open(meta_path, "w"), indent=1)
        paths[h] = (path, meta)
    return paths


# ---------------------------------------------------------------- images and metrics

def read_rgb(mi, path):
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def sq_err(a, b):
    return np.sum((a - b) ** 2, axis=-1)  # |dRGB|^2 per pixel


def to_srgb(img, rng):
    x = np.clip(img / rng, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def rgb_value(v):
    return {"type": "rgb", "value": [v, v, v]}


def regions(dr, mi, export_dir):
    """Per-pixel region label from the pixel-centre primary ray: the mesh (a material's
    flat or smooth, textured or untextured faces), and for small meshes (walls, boxes)
    the dominant axis of the face normal; -1 for misses and for pixels whose 4
    neighbours disagree (edges)."""
    desc = mitsuba_peer.read_export(export_dir)
    d = mitsuba_peer.scene_dict(mi, export_dir, 1, BOUNCES)
    for key in [k for k in d if k.startswith("mesh")]:
        # Geometry only; distinct reflectances keep Mitsuba from merging the meshes into
        # one shape, so each keeps its id.
        d[key]["bsdf"] = {"type": "diffuse", "reflectance": rgb_value(int(key[4:]) / 1000)}
    scene = mi.load_dict(d)
    ids = {s.id(): s for s in scene.shapes()}
    W, H = desc["width"], desc["height"]
    x, y = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    pos = mi.Point2f(mi.Float((x / W).ravel()), mi.Float((y / H).ravel()))
    sensor = scene.sensors()[0]
    ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5))
    si = scene.ray_intersect(ray)
    n = np.array(si.n)  # geometric normal (v1-v0)x(v2-v0) direction
    valid = np.array(si.is_valid())
    labels, names = np.full(W * H, -1, np.int64), []
    for key, shape in ids.items():
        mesh = desc["meshes"][int(key[4:])]
        hit = valid & np.array(si.shape == mi.ShapePtr(shape))
        mat = desc["materials"][mesh["material"]]["name"]
        tags = [t for t, on in (("emitter", "radiance" in mesh), ("smooth", mesh.get("smooth")),
                                ("textured", mesh.get("textured"))) if on]
        if tags:
            mat = f"{mat} ({', '.join(tags)})"
        if mesh["faces"] <= 64:
            axis = np.argmax(np.abs(n), axis=0)
            sign = np.sign(n[axis, np.arange(W * H)])
            for a in range(3):
                for s in (-1, 1):
                    sel = hit & (axis == a) & (sign == s)
                    if sel.any():
                        names.append(f"{mat} n={'+' if s > 0 else '-'}{'XYZ'[a]}")
                        labels[sel] = len(names) - 1
        else:
            names.append(mat)
            labels[hit] = len(names) - 1
    labels = labels.reshape(H, W)
    inner = labels.copy()
    pad = np.pad(labels, 1, constant_values=-2)
    for dy, dx in ((0, 1), (2, 1), (1, 0), (1, 2)):
        inner[pad[dy:dy + H, dx:dx + W] != labels] = -1
    return inner, names


LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


# Region means of thousands of float32 samples agree to about 1e-6 of their value at best
# (each renderer sums in float32): a directly seen emitter is otherwise free of noise,
# and the two renderers' sums of the same L_e differ there by a few 1e-7. The error of a
# region's mean is never taken below FLOAT_FLOOR of it.
FLOAT_FLOOR = 1e-5


def region_stats(d_a, d_b, m_a, m_b, labels, names, extra_masks, min_pixels=20):
    """Per region, for R, G, B and luminance: the means, their ratio Mitsuba/dtracer with
    a 1-sigma error, and z = (Mitsuba - dtracer) / sigma, from the halves' per-pixel
    variances (|A-B|^2/4 per pixel: the halves are independent), each mean's error at
    least FLOAT_FLOOR of it."""
    four = lambda x: np.concatenate([x, (x @ LUMINANCE)[..., None]], axis=-1)
    d_a, d_b, m_a, m_b = four(d_a), four(d_b), four(m_a), four(m_b)
    d, m = 0.5 * (d_a + d_b), 0.5 * (m_a + m_b)
    var_d, var_m = 0.25 * (d_a - d_b) ** 2, 0.25 * (m_a - m_b) ** 2  # per pixel, per channel
    masks = [(names[i], labels == i) for i in range(len(names))] + extra_masks
    out = []
    for name, mask in masks:
        npx = int(mask.sum())
        if npx < min_pixels:
            continue
        md, mm = d[mask].mean(0), m[mask].mean(0)
        se_d = np.maximum(np.sqrt(var_d[mask].sum(0)) / npx, FLOAT_FLOOR * np.abs(md))
        se_m = np.maximum(np.sqrt(var_m[mask].sum(0)) / npx, FLOAT_FLOOR * np.abs(mm))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(md != 0, mm / md, np.where(mm == 0, 1.0, np.inf))
            se = np.nan_to_num(ratio * np.sqrt((se_d / md) ** 2 + (se_m / mm) ** 2))
            z = np.where(mm != md, (mm - md) / np.hypot(se_d, se_m), 0.0)
        out.append({"region": name, "pixels": npx, "dtracer_mean": md[:3].tolist(),
                    "mitsuba_mean": mm[:3].tolist(), "ratio": ratio[:3].tolist(),
                    "ratio_se": se[:3].tolist(), "z": np.nan_to_num(z[:3], posinf=99, neginf=-99).tolist(),
                    "luminance": {"ratio": float(ratio[3]), "ratio_se": float(se[3]),
                                  "z": float(np.nan_to_num(z[3], posinf=99, neginf=-99))}})
    return out


def binomial_quantile(n, p, q):
    """Smallest k with P(X <= k) >= q for X ~ Binomial(n, p)."""
    acc = 0.0
    for k in range(n + 1):
        acc += math.comb(n, k) * p ** k * (1 - p) ** (n - k)
        if acc >= q:
            return k
    return n


def convention_verdict(stats, whole, tolerance):
    """Pass/fail of one scene's check. One test per region, its luminance z: with K
    regions and no difference, about 0.05 K of them lie beyond 2 sigma by chance, so
    the check allows what Binomial(K, 0.05) exceeds 1 time in 100; no channel of any
    region may lie beyond 4 sigma; the whole image's mean luminance must agree within
    `tolerance`."""
    z_lum = [abs(r["luminance"]["z"]) for r in stats]
    z_max = max((abs(z) for r in stats for z in r["z"]), default=0.0)
    beyond2 = sum(z > 2 for z in z_lum)
    allowed = binomial_quantile(len(z_lum), 0.05, 0.99)
    mean_rel = whole["luminance"]["ratio"] - 1
    checks = {
        "whole-image mean within tolerance": abs(mean_rel) <= tolerance,
        "no region beyond 4 sigma": z_max <= 4,
        "regions beyond 2 sigma within chance": beyond2 <= allowed,
    }
    return {"pass": all(checks.values()), "checks": checks, "regions": len(z_lum),
            "beyond_2_sigma": beyond2, "allowed_beyond_2_sigma": allowed, "max_abs_z": z_max,
            "mean_rel_diff": mean_rel, "mean_rel_se": whole["luminance"]["ratio_se"],
            "mean_z": whole["luminance"]["z"], "mean_tolerance": tolerance}


def pixel_centre_hits(mi, export_dir, desc):
    """The exported scene in Mitsuba, and the first hits of rays through the pixel centres."""
    scene = mi.load_dict(mitsuba_peer.scene_dict(mi, export_dir, 1, BOUNCES))
    W, H = desc["width"], desc["height"]
    x, y = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    pos = mi.Point2f(mi.Float((x / W).ravel()), mi.Float((y / H).ravel()))
    ray, _ = scene.sensors()[0].sample_ray(0.0, 0.5, pos, mi.Point2f(0.5))
    return scene, ray, scene.ray_intersect(ray)


def shading_disagreement(mi, export_dir):
    """Share of pixel-centre hits on smooth faces where the view ray lies between the
    geometric and the shading tangent plane: there dtracer (normal flipped to the
    geometric side of the ray) and Mitsuba's two-sided BSDFs (to the shading side) shade
    opposite hemispheres. Tells how much of a smooth region that difference could touch."""
    desc = mitsuba_peer.read_export(export_dir)
    scene, ray, si = pixel_centre_hits(mi, export_dir, desc)
    d = np.array(ray.d)
    ng, ns = np.array(si.n), np.array(si.sh_frame.n)
    valid = np.array(si.is_valid())
    smooth = valid & (np.abs(np.sum(ng * ns, 0)) < 1 - 1e-6)
    differ = smooth & (np.sign(np.sum(d * ng, 0)) != np.sign(np.sum(d * ns, 0)))
    return {"smooth_pixels": int(smooth.sum()), "opposite_side_pixels": int(differ.sum())}


def texture_lookup(mi, export_dir):
    """Mitsuba's kd x texel at pixel-centre hits on textured faces against dtracer's
    lookup (core/render/texture.cpp) evaluated here on the exported texels at the same
    UVs: the largest difference relative to kd, per material."""
    desc = mitsuba_peer.read_export(export_dir)
    if not any(m["textured"] for m in desc["meshes"]):
        return None
    scene, ray, si = pixel_centre_hits(mi, export_dir, desc)
    uv, valid = np.array(si.uv, dtype=np.float64).T, np.array(si.is_valid())
    worst = {}
    for shape in scene.shapes():
        mesh = desc["meshes"][int(shape.id()[4:])]
        hit = valid & np.array(si.shape == mi.ShapePtr(shape))
        if not mesh["textured"] or not hit.any():
            continue
        m = desc["materials"][mesh["material"]]
        t = desc["textures"][m["texture"]]["texels"].astype(np.float64)
        h, w = t.shape[:2]
        px, py = uv[hit, 0] * w - 0.5, (1.0 - uv[hit, 1]) * h - 0.5  # v = 0 at the bottom row
        x0, y0 = np.floor(px), np.floor(py)
        tx, ty = (px - x0)[:, None], (py - y0)[:, None]
        xa, xb = x0.astype(np.int64) % w, (x0.astype(np.int64) + 1) % w
        ya, yb = y0.astype(np.int64) % h, (y0.astype(np.int64) + 1) % h
        texel = ((t[ya, xa] * (1 - tx) + t[ya, xb] * tx) * (1 - ty) + (t[yb, xa] * (1 - tx) + t[yb, xb] * tx) * ty)
        expected = texel * np.array(m["kd"])
        got = np.array(shape.bsdf().eval_diffuse_reflectance(si), dtype=np.float64).T[hit]
        err = float(np.max(np.abs(got - expected)) / max(max(m["kd"]), 1e-30))
        worst[m["name"]] = max(worst.get(m["name"], 0.0), err)
    return worst


def save_figure(scene, images_dir, d_ref, m_ref, d_img, m_img, spp, m_sampler, rng):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(images_dir, exist_ok=True)
    lum = lambda x: x @ np.array([0.2126, 0.7152, 0.0722])
    rows = 2 if d_img is not None else 1
    fig, ax = plt.subplots(rows, 3, figsize=(12, 3.2 * rows), squeeze=False)
    ax[0, 0].imshow(to_srgb(d_ref, rng)); ax[0, 0].set_title("dtracer reference")
    ax[0, 1].imshow(to_srgb(m_ref, rng)); ax[0, 1].set_title("Mitsuba 3 reference")
    # Relative luminance difference, smoothed 5x5 so that noise does not hide a bias.
    k = 5
    def box(x):
        p = np.pad(x, k // 2, mode="edge")
        return sum(p[i:i + x.shape[0], j:j + x.shape[1]] for i in range(k) for j in range(k)) / k**2
    ld, lm = box(lum(d_ref)), box(lum(m_ref))
    rel_diff = (lm - ld) / np.maximum(ld, 1e-3 * max(ld.max(), 1e-30))
    im = ax[0, 2].imshow(rel_diff, cmap="RdBu_r", vmin=-0.1, vmax=0.1)
    ax[0, 2].set_title("(Mitsuba - dtracer) / dtracer, luminance, 5x5 box")
    fig.colorbar(im, ax=ax[0, 2], fraction=0.035)
    if d_img is not None:
        ax[1, 0].imshow(to_srgb(d_img, rng)); ax[1, 0].set_title(f"dtracer {spp} spp")
        ax[1, 1].imshow(to_srgb(m_img, rng)); ax[1, 1].set_title(f"Mitsuba {m_sampler} {spp} spp")
        e_d, e_m = sq_err(d_img, d_ref), sq_err(m_img, d_ref)
        ratio = np.log10(np.maximum(box(e_d), 1e-30) / np.maximum(box(e_m), 1e-30))
        im = ax[1, 2].imshow(ratio, cmap="PuOr_r", vmin=-1.5, vmax=1.5)
        ax[1, 2].set_title(f"log10(dtracer sq. error / Mitsuba's), {spp} spp, 5x5")
        fig.colorbar(im, ax=ax[1, 2], fraction=0.035)
    for a in ax.ravel():
        a.set_xticks([]); a.set_yticks([])
    fig.suptitle(f"{scene}: 320x240, B=5 (tonemap clamp(L/{rng:.3g}) sRGB)")
    fig.tight_layout()
    path = os.path.join(images_dir, f"mitsuba-{scene}.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return rel(path)


# ---------------------------------------------------------------- timed renders

def dtracer_timed(build, scene, out, ref_exr, spps, seed):
    """dtracer as one client renders, single-threaded (dtracer_accuracy --threads 1,
    fixed spp): per spp its render's CPU and wall seconds and its image."""
    d = os.path.join(out, "timed", scene.name, f"dtracer-{seed}")
    shutil.rmtree(d, ignore_errors=True)
    cmd = [os.path.join(build, "dtracer_accuracy")] + scene_args(scene, out) + [
        "--reference", ref_exr, "--size", f"{SIZE[0]}x{SIZE[1]}", "--bounces", str(BOUNCES),
        "--threads", "1", "--study", "fixed", "--fixed-spp", ",".join(map(str, spps)), "--seed", str(seed),
        "--name", scene.name, "--out", d, "--no-plot"]
    _, wall, _, others, load = timed(cmd)
    rows = {}
    with open(os.path.join(d, "accuracy_fixed.csv")) as f:
        header = f.readline().strip().split(",")
        for line in f:
            row = dict(zip(header, line.strip().split(",")))
            rows[int(row["spp"])] = row
    return {spp: {"seed": seed, "spp": spp, "cpu_s": float(rows[spp]["cpu_s"]),
                  "wall_s": float(rows[spp]["wall_s"]), "first": False,
                  "image": os.path.join(d, "maps", f"fixed-{spp}.exr"),
                  "load": load, "others_cores": others / wall}
            for spp in spps}


def mitsuba_timed(exp, out, scene, integrator, configs, seeds):
    """Mitsuba, one thread, every (sampler, spp) of configs for every seed from one loaded
    scene (mitsuba_peer.py --time): one record per render."""
    d = os.path.join(out, "timed", scene.name, "mitsuba")
    cmd = [sys.executable, os.path.join(HERE, "mitsuba_peer.py"), exp, d, "--bounces", str(BOUNCES),
           "--threads", "1", "--variant", VARIANT, "--integrator", integrator,
           "--time"] + [f"{s}:{n}" for s, n in configs] + ["--seeds"] + [str(k) for k in seeds]
    home = tempfile.mkdtemp(prefix="drjit-home-")  # an empty kernel cache: the first render compiles
    try:
        p, wall, _, others, _ = timed(cmd, env=dict(os.environ, HOME=home))
    finally:
        shutil.rmtree(home, ignore_errors=True)
    recs = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
    for r in recs:
        r["others_cores"] = others / wall  # over the whole process: load, compile, renders
    return recs


def read_image(mi, path):
    return np.load(path).astype(np.float64)[..., :3] if path.endswith(".npy") else read_rgb(mi, path)


def summarize(recs, d_ref, ref_var, m_ref, m_ref_var, mi):
    """MSE (mean over the seeds, the reference's own variance taken out) and the least
    CPU time of the timed renders, for one renderer or sampler at one spp."""
    mses, mses_m = [], []
    for r in recs:
        img = read_image(mi, r["image"])
        r["mse"] = float(np.mean(sq_err(img, d_ref))) - ref_var
        r["mse_vs_mitsuba_ref"] = float(np.mean(sq_err(img, m_ref))) - m_ref_var
        r["image"] = rel(r["image"])
        mses.append(r["mse"])
        mses_m.append(r["mse_vs_mitsuba_ref"])
    cpu = [r["cpu_s"] for r in recs if not r["first"]]
    wall = [r["wall_s"] for r in recs if not r["first"]]
    mse = float(np.mean(mses))
    return {"spp": recs[0]["spp"], "mse": mse, "mse_seeds": mses, "mse_vs_mitsuba_ref": float(np.mean(mses_m)),
            "cpu_s": min(cpu), "cpu_runs": cpu, "cpu_spread": max(cpu) / min(cpu) - 1, "wall_runs": wall,
            "efficiency": 1.0 / (mse * min(cpu)),
            "others_cores": float(np.median([r["others_cores"] for r in recs])),
            "load": [r["load"] for r in recs], "runs": recs}


def efficiency(args, mi, scene, exp, out, refs):
    """The timed renders of one scene at every spp; returns per spp the summaries of
    dtracer and of each Mitsuba sampler, the best sampler and the ratios."""
    d_ref, ref_var, m_ref, m_ref_var = refs
    ref_exr = os.path.join(out, "timed", scene.name, "dtracer-reference.exr")
    os.makedirs(os.path.dirname(ref_exr), exist_ok=True)
    mi.Bitmap(d_ref.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(ref_exr)
    shutil.rmtree(os.path.join(out, "timed", scene.name, "mitsuba"), ignore_errors=True)
    low = min(args.spp)
    configs = {spp: [(s, mitsuba_peer.sampler_spp(s, spp))
                     for s in args.samplers if s != "independent" or spp == low] for spp in args.spp}
    seeds = {spp: list(range(1, args.runs[spp] + 1)) for spp in args.spp}
    # Alternate: dtracer seed 1, Mitsuba at the first spp, dtracer seed 2, ...
    steps = [("dt", k) for k in range(1, max(args.runs.values()) + 1)]
    mitsuba_steps = [("mi", spp) for spp in args.spp]
    order = []
    for i in range(max(len(steps), len(mitsuba_steps))):
        order += steps[i:i + 1] + mitsuba_steps[i:i + 1]
    recs = {}
    for kind, what in order:
        log(f"  timed: {'dtracer seed' if kind == 'dt' else 'Mitsuba, every sampler,'} {what}"
            f"{'' if kind == 'dt' else ' spp'} (load {os.getloadavg()[0]:.1f})")
        if kind == "dt":
            spps = [spp for spp in args.spp if what in seeds[spp]]
            for spp, r in dtracer_timed(args.build, scene, out, ref_exr, spps, what).items():
                recs.setdefault((spp, "dtracer"), []).append(r)
        else:
            for r in mitsuba_timed(exp, out, scene, args.timed_integrator or scene.integrator, configs[what],
                                   seeds[what]):
                recs.setdefault((what, r["sampler"]), []).append(r)
    result = {}
    for spp in args.spp:
        s = {who: summarize(recs[spp, who], d_ref, ref_var, m_ref, m_ref_var, mi)
             for who in ["dtracer"] + [c[0] for c in configs[spp]]}
        best = max((c[0] for c in configs[spp]), key=lambda w: s[w]["efficiency"])
        dt = s["dtracer"]
        for who in s:
            s[who]["dtracer_ratio"] = dt["efficiency"] / s[who]["efficiency"]
            s[who]["dtracer_mse_ratio"] = dt["mse"] / s[who]["mse"] if s[who]["spp"] == spp else None
        result[str(spp)] = {"best_sampler": best, "summary": s, "ref_var": ref_var, "mitsuba_ref_var": m_ref_var}
        b = s[best]
        log(f"  {scene.name} {spp} spp: dtracer MSE {dt['mse']:.4g}, {dt['cpu_s']:.2f} CPU s | Mitsuba best "
            f"{best} ({b['spp']} spp) MSE {b['mse']:.4g}, {b['cpu_s']:.2f} CPU s | efficiency dtracer / "
            f"Mitsuba best {b['dtracer_ratio']:.3f}")
    return result


# ---------------------------------------------------------------- conventions check

def conventions(args, dr, mi, exp, halves):
    """Mitsuba's reference against dtracer's, region by region; returns the check and
    the regions (labels, names) for the error shares."""
    d_a, d_b, m_a, m_b = halves
    d_ref, m_ref = 0.5 * (d_a + d_b), 0.5 * (m_a + m_b)
    labels, names = regions(dr, mi, exp)
    extra = []
    lum = d_ref @ LUMINANCE
    # Highlights of glossy materials, picked by the 5x5 mean of both references: picking
    # by one image's own pixels would pick its positive noise.
    pad = np.pad(0.5 * (d_ref + m_ref) @ LUMINANCE, 2, mode="edge")
    smooth_lum = sum(pad[i:i + lum.shape[0], j:j + lum.shape[1]] for i in range(5) for j in range(5)) / 25
    desc = json.load(open(os.path.join(exp, "scene.json")))
    glossy_names = {m["name"] for m in desc["materials"] if max(m["ks"]) > 0}
    for i, name in enumerate(names):
        if name.split(" (")[0].split(" n=")[0] in glossy_names:
            sel = labels == i
            if sel.sum() >= 400:
                thr = np.quantile(smooth_lum[sel], 0.95)
                extra.append((f"{name} highlight (top 5% of its pixels)", sel & (smooth_lum >= thr)))
                extra.append((f"{name} rest", sel & (smooth_lum < thr)))
    whole_mask = ("whole image", np.ones(labels.shape, bool))
    stats = region_stats(d_a, d_b, m_a, m_b, labels, names, extra + [whole_mask])
    whole = [r for r in stats if r["region"] == "whole image"][0]
    # The verdict counts the disjoint regions only (not the highlight/rest splits).
    disjoint = [r for r in stats if r["region"] in names]
    verdict = convention_verdict(disjoint, whole, args.mean_tolerance)
    lookup = texture_lookup(mi, exp)
    if lookup is not None:
        # Bilinear weights in float32 at UVs up to a few tiles: differences of ~1e-5.
        verdict["checks"]["texture lookup matches dtracer's"] = max(lookup.values()) <= 1e-3
        verdict["pass"] = all(verdict["checks"].values())
    noise = sq_err(d_a, d_b) / 4 + sq_err(m_a, m_b) / 4
    diff2 = sq_err(m_ref, d_ref)
    c = {"verdict": verdict, "regions": stats, "texture_lookup_max_rel_diff": lookup,
         "rms_diff": float(diff2.mean()) ** 0.5, "rms_expected_from_noise": float(noise.mean()) ** 0.5,
         "shading_sides": shading_disagreement(mi, exp)}
    for key, mask in (("edge_pixels", labels < 0), ("interior_pixels", labels >= 0)):
        c[key] = {"pixels": int(mask.sum()), "mean_sq_diff": float(diff2[mask].mean()),
                  "expected_from_noise": float(noise[mask].mean())}
    log(f"  conventions: {'PASS' if verdict['pass'] else 'FAIL'}: whole-image mean "
        f"{100 * verdict['mean_rel_diff']:+.4f} % +- {100 * verdict['mean_rel_se']:.4f} % "
        f"(tolerance {100 * args.mean_tolerance:.2f} %), "
        f"{verdict['beyond_2_sigma']} of {verdict['regions']} regions beyond 2 sigma "
        f"(chance allows {verdict['allowed_beyond_2_sigma']}), max |z| {verdict['max_abs_z']:.2f}")
    for r in stats:
        log(f"    {r['region']:<52} {r['pixels']:6d} px ratio {np.round(r['ratio'], 4)} z {np.round(r['z'], 2)}"
            f" z(lum) {r['luminance']['z']:+.2f}")
    return c, labels, names


def error_shares(mi, eff, labels, names, d_ref):
    """Where each renderer's MSE is, at the lowest spp: per region, its share of the whole
    image's MSE (pixels' squared error against dtracer's reference summed over the region
    over the image's pixel count, mean over the seeds; the reference's own variance is
    left in). Also returns the seed-1 images for the figure."""
    spp = str(min(int(s) for s in eff))
    e = eff[spp]
    share, first = {}, {}
    for who in ("dtracer", e["best_sampler"]):
        runs = e["summary"][who]["runs"]
        imgs = [read_image(mi, os.path.join(ROOT, r["image"])) for r in runs]
        err = np.mean([sq_err(img, d_ref) for img in imgs], axis=0)
        for name, mask in [(names[i], labels == i) for i in range(len(names))] + [("edges, misses", labels < 0)]:
            share.setdefault(name, {})[who] = float(err[mask].sum() / err.size)
        first[who] = imgs[0]
    return {"spp": int(spp), "mitsuba_sampler": e["best_sampler"], "share": share}, first


FIREFLY_FACTOR = 10  # a firefly: a pixel above this many times its 3x3 median (docs/accuracy.md)


def fireflies(mi, build, eff):
    """Fireflies in every timed image at the lowest spp, per renderer and sampler, counted
    by build/dtracer_fireflies (Mitsuba's .npy images are written as EXR for it): the
    count per seed and the brightest pixel's ratio to its 3x3 median. None without the
    tool."""
    tool = os.path.join(build, "dtracer_fireflies")
    if not os.path.exists(tool):
        log(f"  fireflies: not counted, {rel(tool)} is not built")
        return None
    spp = str(min(int(s) for s in eff))
    counts = {}
    for who, summary in eff[spp]["summary"].items():
        paths = []
        for r in summary["runs"]:
            path = os.path.join(ROOT, r["image"])
            if path.endswith(".npy"):
                exr = path[:-len(".npy")] + ".exr"
                mi.Bitmap(read_image(mi, path).astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(exr)
                path = exr
            paths.append(path)
        p = subprocess.run([tool, *paths, "--factor", str(FIREFLY_FACTOR)], capture_output=True, text=True,
                           check=True)
        seeds = []
        for line in p.stdout.splitlines():
            m = re.search(r": (\d+) fireflies(?:.*brightest ratio ([0-9.eE+-]+))?", line)
            seeds.append({"fireflies": int(m.group(1)), "brightest_ratio": float(m.group(2) or 0.0)})
        counts[who] = seeds
    return {"spp": int(spp), "factor": FIREFLY_FACTOR, "counts": counts}


# ---------------------------------------------------------------- tables

def timing_noise(results):
    """The spread of the repeated CPU times over every configuration: (median, largest,
    the configuration with the largest), and the load averages seen."""
    spreads, loads = [], []
    for name, r in results["scenes"].items():
        for spp, e in r.get("efficiency", {}).items():
            for who, s in e["summary"].items():
                if len(s["cpu_runs"]) > 1:
                    spreads.append((s["cpu_spread"], f"{name} {spp} spp {who}"))
                loads += s["load"]
    if not spreads:
        return None
    spreads.sort()
    return {"median": spreads[len(spreads) // 2][0], "max": spreads[-1][0], "max_at": spreads[-1][1],
            "load_min": min(loads), "load_max": max(loads)}


def spread(summary):
    n = len(summary["cpu_runs"])
    return f"+{100 * summary['cpu_spread']:.0f} % over {n}" if n > 1 else "one timed render"


def mitsuba_label(r, sampler):
    integrator = r.get("mitsuba_integrator", "path")
    return f"Mitsuba `{sampler}`" + (f" (`{integrator}`)" if integrator != "path" else "")


def print_tables(results):
    print(f"CPU: {results['cpu']}; dtracer {results['dtracer']}; Mitsuba {results['mitsuba']} "
          f"(drjit {results['drjit']}, {results['variant']}, one thread)\n")
    # The headline: dtracer beside Mitsuba's best sampler and its default (independent).
    print("| scene | spp | renderer, sampler: its spp | CPU s | MSE | RMSE | 1/(MSE·CPU s) | "
          "**dtracer ÷ this**, efficiency | dtracer ÷ this, MSE (same spp) |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, r in results["scenes"].items():
        for spp, e in r.get("efficiency", {}).items():
            s, best = e["summary"], e["best_sampler"]
            shown = [("dtracer", "dtracer"), (best, f"{mitsuba_label(r, best)} (best)")]
            if "independent" in s and best != "independent":
                shown.append(("independent", f"{mitsuba_label(r, 'independent')} (default)"))
            for who, label in shown:
                x = s[who]
                ratio = "" if who == "dtracer" else f"**{x['dtracer_ratio']:.2f}**"
                mse_ratio = "" if who == "dtracer" or x["dtracer_mse_ratio"] is None else f"{x['dtracer_mse_ratio']:.2f}"
                print(f"| {name} | {spp} | {label}: {x['spp']} | {x['cpu_s']:.2f} | {x['mse']:.3e} | "
                      f"{max(x['mse'], 0.0) ** 0.5:.3g} | {x['efficiency']:.4g} | {ratio} | {mse_ratio} |")
    print()
    print("| scene | spp | renderer, sampler | its spp | MSE, mean of the seeds (range) | CPU s, least (spread) | "
          "1/(MSE·CPU s) | dtracer ÷ this: efficiency | MSE, at the same spp |")
    print("| --- | ---: | --- | ---: | --- | --- | ---: | ---: | ---: |")
    for name, r in results["scenes"].items():
        for spp, e in r.get("efficiency", {}).items():
            s = e["summary"]
            for who in sorted(s, key=lambda w: (w != "dtracer", -s[w]["efficiency"])):
                x = s[who]
                label = "dtracer" if who == "dtracer" else mitsuba_label(r, who) + (" (best)" if who == e["best_sampler"] else "")
                ratio = "" if who == "dtracer" else f"{x['dtracer_ratio']:.2f}"
                mse_ratio = "" if who == "dtracer" or x["dtracer_mse_ratio"] is None else f"{x['dtracer_mse_ratio']:.2f}"
                print(f"| {name} | {spp} | {label} | {x['spp']} | {x['mse']:.3e} ({min(x['mse_seeds']):.3e}–"
                      f"{max(x['mse_seeds']):.3e}) | {x['cpu_s']:.2f} ({spread(x)}) | "
                      f"{x['efficiency']:.4g} | {ratio} | {mse_ratio} |")
    noise = timing_noise(results)
    if noise:
        print(f"\nTimed renders: CPU seconds of the same configuration differed by {100 * noise['median']:.0f} % "
              f"(median) and up to {100 * noise['max']:.0f} % ({noise['max_at']}) between seeds; load average "
              f"{noise['load_min']:.1f}–{noise['load_max']:.1f} (2 cores).")
    print()
    if any(r.get("fireflies") for r in results["scenes"].values()):
        print("| scene | spp | renderer, sampler | fireflies per seed (pixels above 10× their 3×3 median) | "
              "brightest, × its median |")
        print("| --- | ---: | --- | --- | ---: |")
        for name, r in results["scenes"].items():
            f = r.get("fireflies")
            if not f:
                continue
            for who, seeds in f["counts"].items():
                label = "dtracer" if who == "dtracer" else mitsuba_label(r, who)
                print(f"| {name} | {f['spp']} | {label} | {', '.join(str(x['fireflies']) for x in seeds)} | "
                      f"{max(x['brightest_ratio'] for x in seeds):.3g} |")
        print()
    print("| conventions check (B = 5) | reference spp, dtracer / Mitsuba | whole-image mean luminance, Mitsuba ÷ dtracer − 1 (± 1σ) | "
          "regions | luminance beyond 2σ (chance allows) | max \\|z\\|, any channel | smooth-face pixels shaded from opposite sides | verdict |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for name, r in results["scenes"].items():
        c = r.get("convention")
        if not c:
            continue
        v, sides, ref = c["verdict"], c["shading_sides"], r["reference"]
        print(f"| {name} | {ref['dtracer_spp']} / {ref['mitsuba_spp']} | {100 * v['mean_rel_diff']:+.4f} % "
              f"(± {100 * v['mean_rel_se']:.4f} %) | {v['regions']} | "
              f"{v['beyond_2_sigma']} ({v['allowed_beyond_2_sigma']}) | {v['max_abs_z']:.2f} | "
              f"{sides['opposite_side_pixels']} of {sides['smooth_pixels']} | "
              f"{'**pass**' if v['pass'] else '**FAIL**'} |")
    print()
    for name, r in results["scenes"].items():
        c = r.get("convention")
        if not c:
            continue
        print(f"#### {name}\n")
        print(f"RMS(Mitsuba ref − dtracer ref) = {c['rms_diff']:.4g}, from noise alone {c['rms_expected_from_noise']:.4g}; "
              f"edge pixels ({c['edge_pixels']['pixels']}): mean |ΔRGB|² {c['edge_pixels']['mean_sq_diff']:.3g}, "
              f"noise alone {c['edge_pixels']['expected_from_noise']:.3g}\n")
        if c.get("texture_lookup_max_rel_diff"):
            worst = max(c["texture_lookup_max_rel_diff"].items(), key=lambda kv: kv[1])
            print(f"Texture lookup at pixel-centre hits, Mitsuba's kd × texel against dtracer's formula: largest "
                  f"difference {worst[1]:.2g} of kd ({worst[0]}).\n")
        print("| region | pixels | dtracer mean RGB | Mitsuba ÷ dtracer R, G, B (± 1σ) | z R, G, B | z luminance |")
        print("| --- | ---: | --- | --- | --- | ---: |")
        for reg in c["regions"]:
            rat = ", ".join(f"{a:.4f} ± {b:.4f}" for a, b in zip(reg["ratio"], reg["ratio_se"]))
            print(f"| {reg['region']} | {reg['pixels']} | {', '.join(f'{x:.4g}' for x in reg['dtracer_mean'])} | "
                  f"{rat} | {', '.join(f'{z:+.2f}' for z in reg['z'])} | {reg['luminance']['z']:+.2f} |")
        if "mse_by_region" in r:
            m = r["mse_by_region"]
            print(f"\n| MSE share by region ({m['spp']} spp, vs dtracer reference) | dtracer | Mitsuba `{m['mitsuba_sampler']}` |")
            print("| --- | ---: | ---: |")
            for region, v in m["share"].items():
                print(f"| {region} | {v['dtracer']:.3g} | {v[m['mitsuba_sampler']]:.3g} |")
        print()


# ---------------------------------------------------------------- driver

def git_head():
    try:
        return subprocess.run(["git", "-C", ROOT, "log", "-1", "--format=%h (%cs)"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def cpu_name():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        return re.search(r"Model name:\s*(.*)", out).group(1).strip()
    except Exception:
        return "unknown"


def run_scene(args, dr, mi, scene):
    """Export, references, conventions check and, if it passes, the timed renders."""
    refs_dir = os.path.join(args.out, "refs")
    os.makedirs(refs_dir, exist_ok=True)
    log(f"== {scene.name}: export and references")
    exp = export(args.build, scene, args.out)
    got = {who: reference(args.build, scene, refs_dir, exp, who, args.ref_spp, args.force_refs)
           for who in ("dt", "mi")}
    d_a, d_b, m_a, m_b = (read_rgb(mi, got[who][h][0]) for who in ("dt", "mi") for h in "ab")
    d_ref, m_ref = 0.5 * (d_a + d_b), 0.5 * (m_a + m_b)
    ref_var = float(np.mean(sq_err(d_a, d_b)) / 4)  # mean over pixels of Var(ref), |dRGB|^2
    m_ref_var = float(np.mean(sq_err(m_a, m_b)) / 4)
    r = {"reference": {"dtracer_spp": 2 * got["dt"]["a"][1]["spp"], "mitsuba_spp": 2 * got["mi"]["a"][1]["spp"],
                       "dtracer_kernel_source": got["dt"]["a"][1].get("kernel_source"),
                       "rms_noise": ref_var ** 0.5, "mitsuba_rms_noise": m_ref_var ** 0.5}}
    if r["reference"]["dtracer_kernel_source"] != kernel_source():
        log(f"  note: dtracer's reference was rendered from kernel source "
            f"{r['reference']['dtracer_kernel_source']}, HEAD is {kernel_source()} (--force-refs renders it again)")
    log(f"== {scene.name}: conventions check")
    r["convention"], labels, names = conventions(args, dr, mi, exp, (d_a, d_b, m_a, m_b))
    rng = RANGE.get(scene.name) or float(np.quantile(d_ref @ LUMINANCE, 0.995)) or 1.0
    r["mitsuba_integrator"] = args.timed_integrator or scene.integrator
    if not (r["convention"]["verdict"]["pass"] and args.spp):
        if args.images and args.spp:  # a check-only run leaves the figures of a full one
            r["figure"] = save_figure(scene.name, args.images, d_ref, m_ref, None, None, None, None, rng)
        return r
    log(f"== {scene.name}: timed renders")
    r["efficiency"] = efficiency(args, mi, scene, exp, args.out, (d_ref, ref_var, m_ref, m_ref_var))
    r["mse_by_region"], first = error_shares(mi, r["efficiency"], labels, names, d_ref)
    r["fireflies"] = fireflies(mi, args.build, r["efficiency"])
    if args.images:
        m = r["mse_by_region"]
        r["figure"] = save_figure(scene.name, args.images, d_ref, m_ref, first["dtracer"],
                                  first[m["mitsuba_sampler"]], m["spp"], m["mitsuba_sampler"], rng)
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="*", default=SCENES,
                    help="scenes (also sponza-untextured, koupelna, koupelna-untextured)")
    ap.add_argument("--spp", nargs="*", type=int, default=SPPS,
                    help="timed spp, powers of 4 (ldsampler's); none: the conventions check only")
    ap.add_argument("--runs", nargs="+", default=[],
                    help="seeds per renderer and sampler, at least 2: N (every spp) or SPP=N ... "
                         f"(default {' '.join(f'{k}={v}' for k, v in RUNS.items())}, 2 at any other spp)")
    ap.add_argument("--samplers", nargs="+", default=SAMPLERS + ["independent"], choices=mitsuba_peer.SAMPLERS,
                    metavar="SAMPLER", help="Mitsuba's samplers timed (independent at the lowest spp only; default all five)")
    ap.add_argument("--timed-integrator", choices=("path", "dtpath"),
                    help="Mitsuba's integrator for the timed renders (default: the scene's, which its reference "
                         "and conventions check use); `path` on a real model counts the bias of its ray offsets "
                         "as error")
    ap.add_argument("--ref-spp", type=int, default=REF_SPP, help="spp of each reference, in two halves")
    ap.add_argument("--mean-tolerance", type=float, default=1e-3,
                    help="largest |Mitsuba / dtracer - 1| of a whole image's mean luminance that passes")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "peer"))
    ap.add_argument("--images", default=os.path.join(ROOT, "docs", "images"),
                    help="where the figures go ('' for none)")
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--shared", default=os.environ.get("SHARED", os.path.join(ROOT, "..", "shared")),
                    help="the shared data (real3ds/ holds sponza and koupelna)")
    ap.add_argument("--force-refs", action="store_true", help="render the references again")
    ap.add_argument("--table", action="store_true", help="print the Markdown tables of OUT/results.json and exit")
    args = ap.parse_args()
    args.out, args.build = os.path.abspath(args.out), os.path.abspath(args.build)
    args.images = os.path.abspath(args.images) if args.images else ""
    rpath = os.path.join(args.out, "results.json")
    if args.table:
        print_tables(json.load(open(rpath)))
        return 0
    runs = {spp: RUNS.get(spp, 2) for spp in args.spp}
    for item in args.runs:
        spp, _, n = item.rpartition("=")
        for k in ([int(spp)] if spp else args.spp):
            if k not in runs:
                ap.error(f"--runs {item}: {k} is not one of --spp")
            runs[k] = int(n)
    if any(n < 2 for n in runs.values()):
        ap.error("--runs: at least 2 (a configuration's first Mitsuba render compiles; its time does not count)")
    args.runs = runs
    if len(args.spp) > 1 and set(args.samplers) == {"independent"}:
        ap.error("--samplers: independent is timed at the lowest spp only; name another for the others")
    for spp in args.spp:
        if mitsuba_peer.sampler_spp("ldsampler", spp) is None:
            ap.error(f"--spp {spp}: ldsampler takes 4^k spp only")
    if args.ref_spp % (2 * REF_PASS_SPP):
        ap.error(f"--ref-spp: a multiple of {2 * REF_PASS_SPP}")
    table = scene_table(args.shared)
    unknown = [s for s in args.scenes if s not in table]
    if unknown:
        ap.error(f"unknown scene(s) {unknown}; known: {', '.join(table)}")
    dr, mi, error = mitsuba_peer.import_mitsuba(VARIANT)
    if mi is None:
        print(f"peer_compare: skipped: Mitsuba 3 cannot be imported: {error}")
        return 0
    os.makedirs(args.out, exist_ok=True)
    results = {"cpu": cpu_name(), "dtracer": git_head(), "kernel_source": kernel_source(),
               "mitsuba": mi.__version__, "drjit": dr.__version__, "variant": VARIANT,
               "command": " ".join(["python3", "bench/peer/peer_compare.py"] + sys.argv[1:]),
               "started": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "scenes": {}}
    t_start = time.perf_counter()
    failed = []
    for name in args.scenes:
        scene = table[name]
        if not os.path.exists(model_path(scene, args.out)):
            log(f"== {name}: skipped, {scene.model} is not there")
            continue
        results["scenes"][name] = r = run_scene(args, dr, mi, scene)
        if not r["convention"]["verdict"]["pass"]:
            failed.append(name)
        results["runtime_s"] = time.perf_counter() - t_start
        json.dump(results, open(rpath, "w"), indent=1)
    print_tables(results)
    print(f"peer_compare: {len(results['scenes'])} scenes in {(time.perf_counter() - t_start) / 60:.1f} min; "
          f"wrote {rel(rpath)}; conventions check: "
          f"{'FAIL on ' + ', '.join(failed) + ' (not timed)' if failed else 'pass on every scene'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
