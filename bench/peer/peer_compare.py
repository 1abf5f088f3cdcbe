#!/usr/bin/env python3
"""dtracer against Mitsuba 3: Monte Carlo efficiency, and the conventions check.

    python3 bench/peer/peer_compare.py            # everything (docs/mitsuba-comparison.md)
    python3 bench/peer/peer_compare.py --quick    # one timed run per configuration
    python3 bench/peer/peer_compare.py --table    # the tables of OUT/results.json again

Scenes at 320x240, B = 5. Efficiency: cornell, cornell-mirror, furnace, glossy and
sponza (textured), at 64 and 256 spp. Conventions check: sponza and koupelna, textured
and untextured (the model loaded from a directory without its maps), and every
efficiency scene.

  1. build/dtracer_export writes the scene as dtracer's client holds it (triangles,
     corner normals, UVs, decoded texels); bench/peer/mitsuba_peer.py renders that
     export, and refuses what it could not reproduce.
  2. References, each two independent halves A and B (ref = (A+B)/2; the reference's
     own per-pixel variance is |A-B|^2/4, estimated without bias): dtracer with
     --local-clients 2, Mitsuba with 2 threads and its independent sampler (256-spp
     passes: unbiased, and its pixels are independent, as the check's errors assume).
     Untimed; reused from OUT while they hold at least the spp asked for, dtracer's
     only while core/ and client/ are the git trees they were rendered from.
  3. Timed runs, one process after the other, never concurrently: dtracer with one local
     client (the frame time it prints; CPU = user + sys of server and client); Mitsuba
     with one thread, once per sampler (independent, multijitter, ldsampler), timing
     the render call after a warm-up render that pays the JIT compile (Dr.Jit's kernel
     cache emptied per process by a fresh HOME). Each run records the load average
     before it and the CPU the rest of the machine used while it ran (/proc/stat).
  4. MSE (eq. 6.1 squared: mean over pixels of |dRGB|^2, linear radiance) against the
     dtracer reference minus that reference's own variance; the mean over the runs
     (seeds 1..R). Mitsuba's best sampler: the lower MSE of multijitter and ldsampler in
     this run. Efficiency = 1 / (MSE x time), by wall time and by CPU time.
  5. Conventions check, Mitsuba reference against dtracer reference, per region (material
     group x flat/smooth x textured, walls and boxes also by face orientation; pixels
     whose centre ray and 4 neighbours hit the same region), z = difference of the means
     over its standard error from the halves. Pass: the whole image's mean within
     --mean-tolerance, no region beyond 4 sigma, and no more regions beyond 2 sigma than
     noise gives 1 time in 100 (binomial, p = 0.05 per region).
Writes OUT/results.json and figures (tonemapped clamp(L/range) sRGB) into --images.
Exits 0 with a message when Mitsuba cannot be imported.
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
EFFICIENCY_SCENES = ["cornell", "cornell-mirror", "furnace", "glossy", "sponza"]
CHECK_SCENES = ["sponza", "sponza-untextured", "koupelna", "koupelna-untextured"]
SPPS = [64, 256]
STRATIFIED = ["multijitter", "ldsampler"]
REF_SPP = {"cornell": 8192, "glossy": 16384, "*": 4096}
REF_PASS_SPP = 256  # Mitsuba renders references in passes of at most this many spp
RANGE = {}  # tonemap range per scene for the figures; default: 99.5th percentile of dtracer's ref


def log(*a):
    print(*a, file=sys.stderr, flush=True)


@dataclass
class Scene:
    name: str
    model: str            # relative to the repository root, or absolute
    config: str = None    # relative to the repository root, or None
    textured: bool = True  # False: loaded from a directory that holds the model only


def scene_table(shared):
    table = {s: Scene(s, f"scenes/{s}/{s}.3ds", f"scenes/{s}/{s}.cfg")
             for s in ("cornell", "cornell-mirror", "furnace", "glossy")}
    table["sponza"] = Scene("sponza", os.path.join(shared, "real3ds/sponza-dabrovic/sponza.3ds"))
    table["koupelna"] = Scene("koupelna", os.path.join(shared, "real3ds/lightsprint/koupelna4.3DS"),
                              "docs/examples/koupelna-inside.cfg")
    for base in ("sponza", "koupelna"):
        s = table[base]
        table[f"{base}-untextured"] = Scene(f"{base}-untextured", s.model, s.config, textured=False)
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


def mitsuba(export_dir, out, spp, seed, sampler, passes=1, threads=1, warmup=False, integrator="path"):
    cmd = [sys.executable, os.path.join(HERE, "mitsuba_peer.py"), export_dir, out, "--spp", str(spp),
           "--passes", str(passes), "--bounces", str(BOUNCES), "--seed", str(seed), "--sampler", sampler,
           "--integrator", integrator, "--threads", str(threads)] + (["--warmup"] if warmup else [])
    home = tempfile.mkdtemp(prefix="drjit-home-")  # empty Dr.Jit kernel cache (~/.drjit)
    try:
        p, wall, cpu, others, load = timed(cmd, env=dict(os.environ, HOME=home))
    finally:
        shutil.rmtree(home, ignore_errors=True)
    res = json.loads([l for l in p.stdout.splitlines() if l.startswith("{")][-1])
    res["output"] = rel(res["output"])
    res.update({"cmd": " ".join(rel(c) for c in cmd[1:]), "process_cpu_s": cpu, "load_before": load,
                # the machine's other CPU use over the whole process, scaled to the render call
                "others_cpu_s": others * res["render_wall_s"][0] / wall if warmup else others})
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
    """What dtracer's images depend on: the git trees of core/ and client/ at HEAD, or
    "modified" when the work tree changes them (then dtracer's references are always
    rendered again), or "unknown" outside git."""
    try:
        run = lambda *a: subprocess.run(["git", "-C", ROOT, *a], capture_output=True, text=True, check=True)
        trees = run("rev-parse", "HEAD:core", "HEAD:client").stdout.split()
        dirty = subprocess.run(["git", "-C", ROOT, "diff", "--quiet", "HEAD", "--", "core", "client"]).returncode
        return "modified" if dirty else "+".join(t[:12] for t in trees)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def reference(build, scene, out, exp, who, half, min_half, force):
    """Reference halves a and b: reused if OUT holds them with at least min_half spp
    each (and, for dtracer's, rendered from the same kernel source), else rendered with
    `half` spp each."""
    paths = {}
    source = kernel_source()
    for h, seed, mi_seed in (("a", 100001, 10**6), ("b", 100002, 2 * 10**6)):
        path = os.path.join(out, f"{scene.name}-{who}-ref-{h}.exr")
        meta_path = path + ".json"
        meta = json.load(open(meta_path)) if os.path.exists(meta_path) and os.path.exists(path) else None
        stale = meta is not None and (
            (who == "mi" and meta["run"].get("integrator") != "dtpath") or
            (who == "dt" and (source == "modified" or meta.get("kernel_source") != source)))
        if force or meta is None or stale or meta["spp"] < min_half:
            if who == "dt":
                log(f"  dtracer reference {h}: {half} spp, 2 local clients")
                res = dtracer(build, scene, out, path, half, seed, clients=2)
            else:
                # Mitsuba's path tracer with dtracer's ray offsets (dtpath: Mitsuba's own
                # offsets move sponza's shadow edges), and the independent sampler: its
                # pixels are independent, as the check's standard errors assume, and it
                # is unbiased (ldsampler is not, see docs/mitsuba-comparison.md). Passes
                # use seeds mi_seed + 0, 1, ...: the halves never share one.
                pass_spp = min(REF_PASS_SPP, half)
                passes = -(-half // pass_spp)
                log(f"  Mitsuba reference {h}: {passes * pass_spp} spp, 2 threads, dtpath, independent")
                res = mitsuba(exp, path, pass_spp, mi_seed, "independent", passes=passes, threads=2,
                              integrator="dtpath")
                res["spp_total"] = passes * pass_spp
            meta = {"spp": res.get("spp_total", half), "run": res, "kernel_source": source}
            json.dump(meta, open(meta_path, "w"), indent=1)
        paths[h] = path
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


def region_stats(d_a, d_b, m_a, m_b, labels, names, extra_masks, min_pixels=20):
    """Per region, for R, G, B and luminance: the means, their ratio Mitsuba/dtracer with
    a 1-sigma error, and z = (Mitsuba - dtracer) / sigma, from the halves' per-pixel
    variances (|A-B|^2/4 per pixel: the halves are independent)."""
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
        se_d = np.sqrt(var_d[mask].sum(0)) / npx
        se_m = np.sqrt(var_m[mask].sum(0)) / npx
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


def shading_disagreement(mi, export_dir):
    """Share of pixel-centre hits on smooth faces where the view ray lies between the
    geometric and the shading tangent plane: there dtracer (normal flipped to the
    geometric side of the ray) and Mitsuba's two-sided BSDFs (to the shading side) shade
    opposite hemispheres. Tells how much of a smooth region that difference could touch."""
    desc = mitsuba_peer.read_export(export_dir)
    scene = mi.load_dict(mitsuba_peer.scene_dict(mi, export_dir, 1, BOUNCES))
    W, H = desc["width"], desc["height"]
    x, y = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    pos = mi.Point2f(mi.Float((x / W).ravel()), mi.Float((y / H).ravel()))
    ray, _ = scene.sensors()[0].sample_ray(0.0, 0.5, pos, mi.Point2f(0.5))
    si = scene.ray_intersect(ray)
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
    scene = mi.load_dict(mitsuba_peer.scene_dict(mi, export_dir, 1, BOUNCES))
    W, H = desc["width"], desc["height"]
    x, y = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    pos = mi.Point2f(mi.Float((x / W).ravel()), mi.Float((y / H).ravel()))
    ray, _ = scene.sensors()[0].sample_ray(0.0, 0.5, pos, mi.Point2f(0.5))
    si = scene.ray_intersect(ray)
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


# ---------------------------------------------------------------- the two parts

def load_refs(mi, out, name):
    d_a, d_b = (read_rgb(mi, os.path.join(out, f"{name}-dt-ref-{h}.exr")) for h in "ab")
    m_a, m_b = (read_rgb(mi, os.path.join(out, f"{name}-mi-ref-{h}.exr")) for h in "ab")
    return d_a, d_b, m_a, m_b


def efficiency(args, mi, scene, exp, out):
    """Timed runs at each spp; returns the per-spp summaries and the runs."""
    d_a, d_b, m_a, m_b = load_refs(mi, out, scene.name)
    d_ref, m_ref = 0.5 * (d_a + d_b), 0.5 * (m_a + m_b)
    ref_var = float(np.mean(sq_err(d_a, d_b)) / 4)  # mean over pixels of Var(ref), |dRGB|^2
    m_ref_var = float(np.mean(sq_err(m_a, m_b)) / 4)
    samplers = ["independent"] + STRATIFIED
    result = {}
    for spp in args.spp:
        runs = []
        for k in range(args.runs):
            seed = k + 1
            run = {}
            log(f"  {spp} spp, timed run {k + 1}/{args.runs} (load {os.getloadavg()[0]:.2f})")
            path = os.path.join(out, f"{scene.name}-dt-{spp}-{seed}.exr")
            run["dtracer"] = dtracer(args.build, scene, out, path, spp, seed, clients=1)
            run["dtracer"]["image"] = path
            for sampler in samplers:
                path = os.path.join(out, f"{scene.name}-mi-{sampler}-{spp}-{seed}.exr")
                run[sampler] = mitsuba(exp, path, spp, seed, sampler, passes=1, threads=1, warmup=True)
                run[sampler]["image"] = path
            for who, res in run.items():
                img = read_rgb(mi, res["image"])
                res["image"] = rel(res["image"])
                res["mse"] = float(np.mean(sq_err(img, d_ref))) - ref_var
                res["mse_vs_mitsuba_ref"] = float(np.mean(sq_err(img, m_ref))) - m_ref_var
                res["time_s"] = res["frame_s"] if who == "dtracer" else res["render_wall_s"][0]
                res["cpu_time_s"] = res["cpu_s"] if who == "dtracer" else res["render_cpu_s"][0]
            log("    " + "; ".join(f"{who} {r['time_s']:.2f} s (others {r['others_cpu_s'] / r['time_s']:.2f} cores)"
                                   f" MSE {r['mse']:.4g}" for who, r in run.items()))
            runs.append(run)
        summary = {}
        for who in ["dtracer"] + samplers:
            t = [r[who]["time_s"] for r in runs]
            c = [r[who]["cpu_time_s"] for r in runs]
            mse = float(np.mean([r[who]["mse"] for r in runs]))
            summary[who] = {
                "time_s": float(np.median(t)), "time_range": [min(t), max(t)], "cpu_s": float(np.median(c)),
                "mse": mse, "mse_runs": [r[who]["mse"] for r in runs],
                "mse_vs_mitsuba_ref": float(np.mean([r[who]["mse_vs_mitsuba_ref"] for r in runs])),
                "efficiency": 1 / (mse * float(np.median(t))),
                "efficiency_cpu": 1 / (mse * float(np.median(c))),
                "others_cores": float(np.median([r[who]["others_cpu_s"] / r[who]["time_s"] for r in runs])),
                "load_before": [r[who]["load_before"] for r in runs],
            }
            if who != "dtracer":
                summary[who]["jit_s"] = float(np.median([r[who]["warmup"]["jit_s"] for r in runs]))
        best = min(STRATIFIED, key=lambda s: summary[s]["mse"])
        dt = summary["dtracer"]
        for who in samplers:
            s = summary[who]
            s["mse_ratio"] = dt["mse"] / s["mse"]  # dtracer / this
            s["efficiency_ratio"] = dt["efficiency"] / s["efficiency"]
            s["efficiency_ratio_cpu"] = dt["efficiency_cpu"] / s["efficiency_cpu"]
        result[str(spp)] = {"best_sampler": best, "summary": summary, "runs": runs,
                            "ref_var": ref_var, "mitsuba_ref_var": m_ref_var}
        b = summary[best]
        log(f"  {scene.name} {spp} spp: dtracer {dt['time_s']:.2f} s MSE {dt['mse']:.4g} | Mitsuba {best} "
            f"{b['time_s']:.2f} s MSE {b['mse']:.4g} | MSE ratio {b['mse_ratio']:.3f}, efficiency ratio "
            f"{b['efficiency_ratio']:.3f} (CPU {b['efficiency_ratio_cpu']:.3f}); vs independent "
            f"{summary['independent']['efficiency_ratio']:.3f}")
    return result


def conventions(args, dr, mi, scene, exp, out, eff):
    d_a, d_b, m_a, m_b = load_refs(mi, out, scene.name)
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
    ref_var = float(np.mean(sq_err(d_a, d_b)) / 4)
    m_ref_var = float(np.mean(sq_err(m_a, m_b)) / 4)
    noise = sq_err(d_a, d_b) / 4 + sq_err(m_a, m_b) / 4
    diff2 = sq_err(m_ref, d_ref)
    c = {"verdict": verdict, "regions": stats, "texture_lookup_max_rel_diff": lookup,
         "rms_diff": float(diff2.mean()) ** 0.5, "rms_expected_from_noise": (ref_var + m_ref_var) ** 0.5,
         "ref_spp": {"dtracer": 2 * json.load(open(os.path.join(out, f"{scene.name}-dt-ref-a.exr.json")))["spp"],
                     "mitsuba": 2 * json.load(open(os.path.join(out, f"{scene.name}-mi-ref-a.exr.json")))["spp"]},
         "shading_sides": shading_disagreement(mi, exp)}
    for key, mask in (("edge_pixels", labels < 0), ("interior_pixels", labels >= 0)):
        c[key] = {"pixels": int(mask.sum()), "mean_sq_diff": float(diff2[mask].mean()),
                  "expected_from_noise": float(noise[mask].mean())}
    # Where each renderer's error comes from at the lowest spp (share of the image MSE by
    # region, raw squared error against the dtracer reference, mean over the runs).
    img = {"dtracer": None, "mitsuba": None}
    if eff:
        spp = str(min(int(s) for s in eff))
        e = eff[spp]
        share = {}
        for who, key in (("dtracer", "dtracer"), ("mitsuba", e["best_sampler"])):
            err = np.mean([sq_err(read_rgb(mi, os.path.join(ROOT, r[key]["image"])), d_ref)
                           for r in e["runs"]], axis=0)
            for name, mask in [(names[i], labels == i) for i in range(len(names))] + [
                    ("edges, misses", labels < 0)]:
                share.setdefault(name, {})[who] = float(err[mask].sum() / err.size)
            img[who] = read_rgb(mi, os.path.join(ROOT, e["runs"][0][key]["image"]))
        c["mse_by_region"] = {"spp": int(spp), "mitsuba_sampler": e["best_sampler"], "share": share}
    if args.images:
        rng = RANGE.get(scene.name) or float(np.quantile(lum, 0.995)) or 1.0
        c["figure"] = save_figure(scene.name, args.images, d_ref, m_ref, img["dtracer"], img["mitsuba"],
                                  c.get("mse_by_region", {}).get("spp"),
                                  c.get("mse_by_region", {}).get("mitsuba_sampler"), rng)
    log(f"  conventions: {'PASS' if verdict['pass'] else 'FAIL'}: whole-image mean "
        f"{100 * verdict['mean_rel_diff']:+.4f} % +- {100 * verdict['mean_rel_se']:.4f} % "
        f"(tolerance {100 * args.mean_tolerance:.2f} %), "
        f"{verdict['beyond_2_sigma']} of {verdict['regions']} regions beyond 2 sigma "
        f"(chance allows {verdict['allowed_beyond_2_sigma']}), max |z| {verdict['max_abs_z']:.2f}")
    for r in stats:
        log(f"    {r['region']:<52} {r['pixels']:6d} px ratio {np.round(r['ratio'], 4)} z {np.round(r['z'], 2)}"
            f" z(lum) {r['luminance']['z']:+.2f}")
    return c


# ---------------------------------------------------------------- tables

def fmt_t(s):
    return f"{s['time_s']:.2f} ({s['time_range'][0]:.2f}-{s['time_range'][1]:.2f})"


def print_tables(results):
    print("| scene | spp | renderer, sampler | time s, median (range) | CPU s | other load, cores | MSE | "
          "1/(MSE·time) | dtracer ÷ this: MSE | efficiency, wall | efficiency, CPU |")
    print("| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, r in results["scenes"].items():
        for spp, e in r.get("efficiency", {}).items():
            s, best = e["summary"], e["best_sampler"]
            other = [x for x in STRATIFIED if x != best][0]
            rows = [("dtracer (1 client, frame time)", s["dtracer"], False),
                    (f"Mitsuba 3, `{best}` (best; `{other}` MSE {s[other]['mse']:.3e})", s[best], True),
                    ("Mitsuba 3, `independent`", s["independent"], True)]
            for label, x, ratio in rows:
                ratios = (f"{x['mse_ratio']:.2f} | **{x['efficiency_ratio']:.2f}** | {x['efficiency_ratio_cpu']:.2f}"
                          if ratio else " | | ")
                print(f"| {name} | {spp} | {label} | {fmt_t(x)} | {x['cpu_s']:.2f} | {x['others_cores']:.2f} | "
                      f"{x['mse']:.3e} | {x['efficiency']:.4g} | {ratios} |")
    print()
    print("| conventions check (B = 5) | reference spp, dtracer / Mitsuba | whole-image mean luminance, Mitsuba ÷ dtracer − 1 (± 1σ) | "
          "regions | luminance beyond 2σ (chance allows) | max \\|z\\|, any channel | smooth-face pixels shaded from opposite sides | verdict |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for name, r in results["scenes"].items():
        c = r.get("convention")
        if not c:
            continue
        v, sides = c["verdict"], c["shading_sides"]
        print(f"| {name} | {c['ref_spp']['dtracer']} / {c['ref_spp']['mitsuba']} | {100 * v['mean_rel_diff']:+.4f} % "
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
        if "mse_by_region" in c:
            m = c["mse_by_region"]
            print(f"\n| MSE share by region ({m['spp']} spp, vs dtracer reference) | dtracer | Mitsuba `{m['mitsuba_sampler']}` |")
            print("| --- | ---: | ---: |")
            for region, v in m["share"].items():
                print(f"| {region} | {v['dtracer']:.3g} | {v['mitsuba']:.3g} |")
        print()


# ---------------------------------------------------------------- driver

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="one timed run per configuration; references that must be rendered (none in "
                         "OUT, or dtracer's from another kernel) get a quarter of the spp: the rerun "
                         "after a kernel change")
    ap.add_argument("--scenes", nargs="*", default=EFFICIENCY_SCENES, help="efficiency scenes")
    ap.add_argument("--check-scenes", nargs="*", default=CHECK_SCENES,
                    help="scenes of the conventions check only (the efficiency scenes are checked too)")
    ap.add_argument("--spp", nargs="+", type=int, default=SPPS, help="timed spp (ldsampler: 4^k)")
    ap.add_argument("--runs", type=int, default=2, help="timed runs (seeds 1..R) per renderer, sampler, spp")
    ap.add_argument("--ref-spp", nargs="+", default=[],
                    help="spp per reference (two halves of half each): N, or SCENE=N ...")
    ap.add_argument("--mean-tolerance", type=float, default=1e-3,
                    help="largest |Mitsuba / dtracer - 1| of a whole image's mean luminance that passes")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "peer"))
    ap.add_argument("--images", default=os.path.join(ROOT, "docs", "images"),
                    help="where the figures go ('' for none)")
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--shared", default=os.environ.get("SHARED", os.path.join(ROOT, "..", "shared")),
                    help="the shared data (real3ds/ holds sponza and koupelna)")
    ap.add_argument("--force-refs", action="store_true", help="re-render references that exist")
    ap.add_argument("--table", action="store_true", help="print the Markdown tables of OUT/results.json and exit")
    args = ap.parse_args()
    args.out, args.build = os.path.abspath(args.out), os.path.abspath(args.build)
    args.images = os.path.abspath(args.images) if args.images else ""
    rpath = os.path.join(args.out, "results.json")
    if args.table:
        print_tables(json.load(open(rpath)))
        return 0
    if args.quick:
        args.runs = 1
    dr, mi, error = mitsuba_peer.import_mitsuba("llvm_ad_rgb")
    if mi is None:
        print(f"peer_compare: skipped: Mitsuba 3 cannot be imported: {error}")
        return 0
    for spp in args.spp:
        if round(math.log(spp, 4)) != math.log(spp, 4):
            ap.error(f"--spp {spp}: ldsampler takes 4^k spp only")
    table = scene_table(args.shared)
    unknown = [s for s in args.scenes + args.check_scenes if s not in table]
    if unknown:
        ap.error(f"unknown scene(s) {unknown}; known: {', '.join(table)}")
    ref_spp = dict(REF_SPP)
    for item in args.ref_spp:  # a bare N replaces every default, SCENE=N one scene's
        name, _, n = item.rpartition("=")
        if not name:
            ref_spp = {"*": int(n)}
    for item in args.ref_spp:
        name, _, n = item.rpartition("=")
        if name:
            ref_spp[name] = int(n)
    os.makedirs(args.out, exist_ok=True)
    results = json.load(open(rpath)) if os.path.exists(rpath) else {}
    results.update({"mitsuba": mi.__version__, "drjit": dr.__version__, "command": " ".join(sys.argv[1:]),
                    "cpu": cpu_name(), "started": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())})
    results.setdefault("scenes", {})
    t_start = time.perf_counter()
    names = [n for n in args.scenes + [s for s in args.check_scenes if s not in args.scenes]
             if os.path.exists(model_path(table[n], args.out)) or log(f"== {n}: skipped, {table[n].model} is not there")]
    # The efficiency scenes' references first (untimed, 2 threads each), so that their
    # timed runs follow one another in one stretch; then the check-only scenes.
    exports, failed = {}, []
    for group in ([n for n in names if n in args.scenes], [n for n in names if n not in args.scenes]):
        for name in group:
            log(f"== {name}: export and references")
            exports[name] = export(args.build, table[name], args.out)
            # --quick: whatever references OUT holds, else a quarter of the spp.
            half = ref_spp.get(name, ref_spp.get(name.replace("-untextured", ""), ref_spp["*"])) // 2
            for who in ("dt", "mi"):
                reference(args.build, table[name], args.out, exports[name], who,
                          half // 4 if args.quick else half, 1 if args.quick else half, args.force_refs)
        for name in group:
            r = results["scenes"].setdefault(name, {})
            if name in args.scenes:
                log(f"== {name}: timed runs")
                r["efficiency"] = efficiency(args, mi, table[name], exports[name], args.out)
            log(f"== {name}: conventions check")
            r["convention"] = conventions(args, dr, mi, table[name], exports[name], args.out, r.get("efficiency"))
            if not r["convention"]["verdict"]["pass"]:
                failed.append(name)
            results["runtime_s"] = time.perf_counter() - t_start
            json.dump(results, open(rpath, "w"), indent=1)
    print_tables(results)
    print(f"peer_compare: {len(names)} scenes in {(time.perf_counter() - t_start) / 60:.1f} min; "
          f"wrote {rel(rpath)}; conventions check: "
          f"{'FAIL on ' + ', '.join(failed) if failed else 'pass on every scene'}")
    return 1 if failed else 0


def cpu_name():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        return re.search(r"Model name:\s*(.*)", out).group(1).strip()
    except Exception:
        return "unknown"


if __name__ == "__main__":
    sys.exit(main())
