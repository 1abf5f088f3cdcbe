#!/usr/bin/env python3
"""dtracer against Mitsuba 3: Monte Carlo efficiency and the end-to-end conventions check.

    python3 bench/peer/peer_compare.py [--scenes cornell glossy] [--ref-spp 4096] [--runs 3]
                                  [--out out/peer] [--images docs/images] [--build build]

Per scene (shared scenes of this repo, 320x240, B = 5):
  1. build/dtracer_export writes the scene as dtracer loaded it; bench/peer/mitsuba_peer.py
     renders that export, so both renderers see the identical triangles.
  2. References, each as two independent halves A and B (ref = (A+B)/2, so the
     reference's own per-pixel variance is estimated without bias by |A-B|^2/4):
     dtracer with --local-clients 2, Mitsuba with 2 threads (references are not timed).
  3. Timed runs at 64 spp, one after another, never concurrently: dtracer with one
     local client, headless (the frame time it prints); Mitsuba single-threaded
     (dr.set_thread_count(1)), timing only the render call after a warm-up render that
     pays the JIT compile (reported separately; Dr.Jit's kernel cache is emptied per run
     by a fresh HOME).
  4. MSE (eq. 6.1 squared: mean over pixels of |dRGB|^2, linear radiance) of every
     timed image against the dtracer reference, minus the reference's own variance;
     efficiency = 1 / (MSE * time).
  5. Convention check: Mitsuba reference against dtracer reference, RMS and mean ratio
     per channel, whole image and per region (per material group and face orientation,
     pixels whose centre ray and 4 neighbours hit the same region), with standard errors
     from the halves.
Writes OUT/results.json and PNGs (tonemapped clamp(L/range) sRGB) into --images.
Exits 0 with a message when Mitsuba cannot be imported.
"""
import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import mitsuba_peer  # noqa: E402

SIZE = (320, 240)
BOUNCES = 5
SPP = 64
RANGE = {"cornell": 1.0, "glossy": 1.0, "cornell-mirror": 1.0}


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


# ---------------------------------------------------------------- renders

def dtracer(build, scene, out, spp, seed, clients=1):
    cmd = [os.path.join(build, "dtracer_server"), f"scenes/{scene}/{scene}.3ds",
           f"scenes/{scene}/{scene}.cfg", str(SIZE[0]), str(SIZE[1]), "--headless",
           "--local-clients", str(clients), "--algorithm", "pt", "--spp", str(spp), "--psm", "off",
           "--bounces", str(BOUNCES), "--seed", str(seed), "-o", out]
    c0, t0 = children_cpu(), time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, children_cpu() - c0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{p.stderr}")
    m = re.search(r"(?:rendered in|\) in) ([0-9.eE+-]+) s", p.stderr)  # before and after b1a67a4
    return {"cmd": " ".join(cmd), "frame_s": float(m.group(1)), "process_wall_s": wall,
            "process_cpu_s": cpu}


def mitsuba(export_dir, out, spp, seed, passes=1, threads=1, warmup=False):
    cmd = [sys.executable, os.path.join(HERE, "mitsuba_peer.py"), export_dir, out, "--spp", str(spp),
           "--passes", str(passes), "--bounces", str(BOUNCES), "--seed", str(seed),
           "--threads", str(threads)] + (["--warmup"] if warmup else [])
    home = tempfile.mkdtemp(prefix="drjit-home-")  # empty Dr.Jit kernel cache (~/.drjit)
    try:
        env = dict(os.environ, HOME=home)
        c0 = children_cpu()
        p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
        cpu = children_cpu() - c0
    finally:
        shutil.rmtree(home, ignore_errors=True)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{p.stderr}")
    line = [l for l in p.stdout.splitlines() if l.startswith("{")][-1]
    res = json.loads(line)
    res["cmd"] = " ".join(cmd[1:])
    res["process_cpu_s"] = cpu
    return res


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
    """Per-pixel region label from the pixel-centre primary ray: the mesh's material, and
    for small meshes (walls, boxes) the dominant axis of the face normal; -1 for misses
    and for pixels whose 4 neighbours disagree (edges)."""
    desc = json.load(open(os.path.join(export_dir, "scene.json")))
    d = mitsuba_peer.scene_dict(mi, export_dir, 1, BOUNCES)
    for key in [k for k in d if k.startswith("mesh")]:
        # Geometry only (no Python BSDF needed); distinct reflectances keep Mitsuba from
        # merging the meshes into one shape, so each keeps its id.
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
        if "radiance" in mesh:
            mat = f"{mat} (emitter)"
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


def region_stats(d_a, d_b, m_a, m_b, labels, names, extra_masks):
    """Mean ratio Mitsuba/dtracer per channel and region with a 1-sigma error from the
    halves' per-pixel variance estimates."""
    d, m = 0.5 * (d_a + d_b), 0.5 * (m_a + m_b)
    var_d, var_m = 0.25 * (d_a - d_b) ** 2, 0.25 * (m_a - m_b) ** 2  # per pixel, per channel
    masks = [(names[i], labels == i) for i in range(len(names))] + extra_masks
    out = []
    for name, mask in masks:
        npx = int(mask.sum())
        if npx < 20:
            continue
        md, mm = d[mask].mean(0), m[mask].mean(0)
        se_d = np.sqrt(var_d[mask].sum(0)) / npx
        se_m = np.sqrt(var_m[mask].sum(0)) / npx
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = mm / md
            se = ratio * np.sqrt((se_d / md) ** 2 + (se_m / mm) ** 2)
        out.append({"region": name, "pixels": npx, "dtracer_mean": md.tolist(),
                    "mitsuba_mean": mm.tolist(), "ratio": ratio.tolist(), "ratio_se": se.tolist()})
    return out


def save_figures(scene, images_dir, d_ref, m_ref, d_64, m_64, rng, var_floor):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(images_dir, exist_ok=True)
    lum = lambda x: x @ np.array([0.2126, 0.7152, 0.0722])
    fig, ax = plt.subplots(2, 3, figsize=(12, 6.4))
    ax[0, 0].imshow(to_srgb(d_ref, rng)); ax[0, 0].set_title("dtracer reference")
    ax[0, 1].imshow(to_srgb(m_ref, rng)); ax[0, 1].set_title("Mitsuba 3 reference")
    # Relative luminance difference, smoothed 5x5 so that noise does not hide a bias.
    k = 5
    def box(x):
        p = np.pad(x, k // 2, mode="edge")
        return sum(p[i:i + x.shape[0], j:j + x.shape[1]] for i in range(k) for j in range(k)) / k**2
    ld, lm = box(lum(d_ref)), box(lum(m_ref))
    rel = (lm - ld) / np.maximum(ld, 1e-3)
    im = ax[0, 2].imshow(rel, cmap="RdBu_r", vmin=-0.1, vmax=0.1)
    ax[0, 2].set_title("(Mitsuba - dtracer) / dtracer, luminance, 5x5 box")
    fig.colorbar(im, ax=ax[0, 2], fraction=0.035)
    ax[1, 0].imshow(to_srgb(d_64, rng)); ax[1, 0].set_title(f"dtracer {SPP} spp")
    ax[1, 1].imshow(to_srgb(m_64, rng)); ax[1, 1].set_title(f"Mitsuba {SPP} spp")
    e_d, e_m = sq_err(d_64, d_ref), sq_err(m_64, d_ref)
    ratio = np.log10(np.maximum(box(e_d), 1e-12) / np.maximum(box(e_m), 1e-12))
    im = ax[1, 2].imshow(ratio, cmap="PuOr_r", vmin=-1.5, vmax=1.5)
    ax[1, 2].set_title(f"log10(dtracer sq. error / Mitsuba's), {SPP} spp, 5x5")
    fig.colorbar(im, ax=ax[1, 2], fraction=0.035)
    for a in ax.ravel():
        a.set_xticks([]); a.set_yticks([])
    fig.suptitle(f"{scene}: 320x240, B=5 (tonemap clamp(L/{rng}) sRGB)")
    fig.tight_layout()
    path = os.path.join(images_dir, f"mitsuba-{scene}.png")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


# ---------------------------------------------------------------- tables

def print_tables(results):
    print("| scene | renderer | spp | time s (median; range) | MSE | efficiency 1/(MSE*time) | ratio dtracer/Mitsuba |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for scene, r in results["scenes"].items():
        s = r["summary"]
        for who, label in (("dtracer", "dtracer (1 client, frame time)"), ("mitsuba", "Mitsuba 3 (1 thread, render call)")):
            t = s["time_runs"][who]
            ratio = f"**{s['efficiency_ratio']:.3f}**" if who == "dtracer" else ""
            print(f"| {scene} | {label} | {s[who]['spp']} | {s[who]['time_s']:.2f} ({min(t):.2f}-{max(t):.2f}) | "
                  f"{s[who]['mse']:.3e} | {s[who]['efficiency']:.1f} | {ratio} |")
    print()
    print("| scene | dtracer CPU s | Mitsuba CPU s | efficiency ratio by CPU time | MSE ratio dtracer/Mitsuba | "
          "same, vs Mitsuba's reference | MSE ratio without edge pixels | Mitsuba JIT s (first call extra) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for scene, r in results["scenes"].items():
        s = r["summary"]
        cd, cm = s["dtracer"]["cpu_s_process"], s["mitsuba"]["cpu_s_render"]
        ecpu = (s["mitsuba"]["mse"] * cm) / (s["dtracer"]["mse"] * cd)
        sh = r["mse_by_region"]
        edge = sh["edges, misses"]
        tot_d = sum(v["dtracer"] for k, v in sh.items() if k != "top 0.1% pixels")
        tot_m = sum(v["mitsuba"] for k, v in sh.items() if k != "top 0.1% pixels")
        inner = (tot_d - edge["dtracer"]) / (tot_m - edge["mitsuba"])
        print(f"| {scene} | {cd:.2f} | {cm:.2f} | {ecpu:.3f} | {s['mse_ratio_dtracer_over_mitsuba']:.2f} | "
              f"{s['vs_mitsuba_ref']['dtracer_mse'] / s['vs_mitsuba_ref']['mitsuba_mse']:.2f} | {inner:.2f} | "
              f"{s['mitsuba']['jit_s_median']:.2f} ({s['mitsuba']['first_call_extra_s_median']:.2f}) |")
    print()
    for scene, r in results["scenes"].items():
        c = r["convention"]
        print(f"{scene}: reference spp {r['ref_spp']} each; RMS(Mitsuba ref - dtracer ref) = {c['rms_diff']:.4g}, "
              f"expected from noise alone {c['rms_expected_from_noise']:.4g}; mean ratio Mitsuba/dtracer per channel "
              f"{', '.join(f'{x:.4f}' for x in c['mean_ratio'])}")
        for key in ("edge_pixels", "interior_pixels"):
            if key in c:
                print(f"- {key.replace('_', ' ')} ({c[key]['pixels']}): mean |dRGB|^2 {c[key]['mean_sq_diff']:.3g}, "
                      f"noise alone {c[key]['expected_from_noise']:.3g}")
        print()
        print("| region | pixels | dtracer mean RGB | Mitsuba/dtracer R, G, B (+- 1 sigma) |")
        print("| --- | --- | --- | --- |")
        for reg in c["regions"]:
            rat = ", ".join(f"{a:.4f} +- {b:.4f}" for a, b in zip(reg["ratio"], reg["ratio_se"]))
            print(f"| {reg['region']} | {reg['pixels']} | {', '.join(f'{x:.4g}' for x in reg['dtracer_mean'])} | {rat} |")
        print()
        print("| MSE share by region (64 spp, vs dtracer reference) | dtracer | Mitsuba |")
        print("| --- | --- | --- |")
        for name, v in r["mse_by_region"].items():
            print(f"| {name} | {v['dtracer']:.3g} | {v['mitsuba']:.3g} |")
        print()


# ---------------------------------------------------------------- driver

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["cornell", "glossy"])
    ap.add_argument("--ref-spp", nargs="+", default=["4096"],
                    help="spp per reference (two halves of half each): N, or SCENE=N ...")
    ap.add_argument("--runs", type=int, default=3, help="timed runs per renderer and scene")
    ap.add_argument("--out", default="out/peer")
    ap.add_argument("--images", default=os.path.join(ROOT, "docs", "images"))
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--force-refs", action="store_true", help="re-render references that exist")
    ap.add_argument("--analyse-only", action="store_true",
                    help="render nothing: recompute the analysis and figures from OUT's files and results.json")
    ap.add_argument("--table", action="store_true", help="print the Markdown tables of OUT/results.json and exit")
    args = ap.parse_args()
    if args.table:
        print_tables(json.load(open(os.path.join(args.out, "results.json"))))
        return 0

    dr, mi, error = mitsuba_peer.import_mitsuba("llvm_ad_rgb")
    if mi is None:
        print(f"peer_compare: skipped: Mitsuba 3 cannot be imported: {error}")
        return 0
    os.makedirs(args.out, exist_ok=True)
    results = {"mitsuba": mi.__version__, "drjit": dr.__version__, "scenes": {}}
    ref_spp = {}
    for item in args.ref_spp:
        name, _, n = item.rpartition("=")
        ref_spp[name or "*"] = int(n)
    for scene in args.scenes:
        half = ref_spp.get(scene, ref_spp.get("*", 4096)) // 2
        log(f"== {scene}")
        exp = os.path.join(args.out, f"export-{scene}")
        subprocess.run([os.path.join(args.build, "dtracer_export"), f"scenes/{scene}/{scene}.3ds",
                        f"scenes/{scene}/{scene}.cfg", exp, str(SIZE[0]), str(SIZE[1])],
                       cwd=ROOT, check=True, capture_output=True)
        if args.analyse_only:  # keep the recorded runs; recompute everything derived from the files
            r = json.load(open(os.path.join(args.out, "results.json")))["scenes"][scene]
        else:
            r = {"refs": {}, "runs": [], "ref_spp": 2 * half}
        # References (untimed for the table; times kept for the record).
        for h, seed in () if args.analyse_only else (("a", 100001), ("b", 100002)):
            path = os.path.join(args.out, f"{scene}-dt-ref-{h}.exr")
            if args.force_refs or not os.path.exists(path):
                log(f"dtracer reference {h}: {half} spp, 2 local clients")
                r["refs"][f"dtracer_{h}"] = dtracer(args.build, scene, path, half, seed, clients=2)
            path = os.path.join(args.out, f"{scene}-mi-ref-{h}.exr")
            if args.force_refs or not os.path.exists(path):
                log(f"Mitsuba reference {h}: {half} spp, 2 threads")
                r["refs"][f"mitsuba_{h}"] = mitsuba(exp, path, 256, seed * 10, passes=half // 256,
                                                    threads=2)
        d_a, d_b = (read_rgb(mi, os.path.join(args.out, f"{scene}-dt-ref-{h}.exr")) for h in "ab")
        m_a, m_b = (read_rgb(mi, os.path.join(args.out, f"{scene}-mi-ref-{h}.exr")) for h in "ab")
        d_ref, m_ref = 0.5 * (d_a + d_b), 0.5 * (m_a + m_b)
        ref_var = float(np.mean(sq_err(d_a, d_b)) / 4)  # mean over pixels of Var(ref) (|dRGB|^2)
        m_ref_var = float(np.mean(sq_err(m_a, m_b)) / 4)
        # Timed runs, alternating, one after the other.
        for k in range(0 if args.analyse_only else args.runs):
            seed = k + 1
            dpath = os.path.join(args.out, f"{scene}-dt-{SPP}-{seed}.exr")
            mpath = os.path.join(args.out, f"{scene}-mi-{SPP}-{seed}.exr")
            log(f"timed run {k + 1}/{args.runs}: dtracer")
            dres = dtracer(args.build, scene, dpath, SPP, seed, clients=1)
            log(f"timed run {k + 1}/{args.runs}: Mitsuba")
            mres = mitsuba(exp, mpath, SPP, seed, passes=1, threads=1, warmup=True)
            for res, path in ((dres, dpath), (mres, mpath)):
                img = read_rgb(mi, path)
                raw = float(np.mean(sq_err(img, d_ref)))
                res["mse_raw"], res["mse"] = raw, raw - ref_var
                res["mse_vs_mitsuba_ref"] = float(np.mean(sq_err(img, m_ref))) - m_ref_var
            r["runs"].append({"dtracer": dres, "mitsuba": mres})
            log(f"  dtracer frame {dres['frame_s']:.3f} s mse {dres['mse']:.4g};"
                f" Mitsuba render {mres['render_wall_s'][0]:.3f} s mse {mres['mse']:.4g}")
        # Summary.
        t_d = float(np.median([x["dtracer"]["frame_s"] for x in r["runs"]]))
        t_m = float(np.median([x["mitsuba"]["render_wall_s"][0] for x in r["runs"]]))
        c_d = float(np.median([x["dtracer"]["process_cpu_s"] for x in r["runs"]]))
        c_m = float(np.median([x["mitsuba"]["render_cpu_s"][0] for x in r["runs"]]))
        e_d = float(np.mean([x["dtracer"]["mse"] for x in r["runs"]]))
        e_m = float(np.mean([x["mitsuba"]["mse"] for x in r["runs"]]))
        e_d2 = float(np.mean([x["dtracer"]["mse_vs_mitsuba_ref"] for x in r["runs"]]))
        e_m2 = float(np.mean([x["mitsuba"]["mse_vs_mitsuba_ref"] for x in r["runs"]]))
        jit = [x["mitsuba"]["warmup"]["jit_s"] for x in r["runs"]]
        first = [x["mitsuba"]["warmup"]["wall_s"] - x["mitsuba"]["render_wall_s"][0] for x in r["runs"]]
        r["summary"] = {
            "dtracer": {"spp": SPP, "time_s": t_d, "cpu_s_process": c_d, "mse": e_d,
                        "efficiency": 1 / (e_d * t_d)},
            "mitsuba": {"spp": SPP, "time_s": t_m, "cpu_s_render": c_m, "mse": e_m,
                        "efficiency": 1 / (e_m * t_m), "jit_s_median": float(np.median(jit)),
                        "first_call_extra_s_median": float(np.median(first))},
            "efficiency_ratio": (1 / (e_d * t_d)) / (1 / (e_m * t_m)),
            "mse_ratio_dtracer_over_mitsuba": e_d / e_m,
            "vs_mitsuba_ref": {"dtracer_mse": e_d2, "mitsuba_mse": e_m2,
                               "efficiency_ratio": (e_m2 * t_m) / (e_d2 * t_d)},
            "mse_runs": {"dtracer": [x["dtracer"]["mse"] for x in r["runs"]],
                         "mitsuba": [x["mitsuba"]["mse"] for x in r["runs"]]},
            "time_runs": {"dtracer": [x["dtracer"]["frame_s"] for x in r["runs"]],
                          "mitsuba": [x["mitsuba"]["render_wall_s"][0] for x in r["runs"]]},
            "ref_var": ref_var, "mitsuba_ref_var": m_ref_var,
        }
        # Convention check.
        labels, names = regions(dr, mi, exp)
        extra = []
        lum = d_ref @ np.array([0.2126, 0.7152, 0.0722])
        for i, name in enumerate(names):
            if name.startswith("phong"):
                sel = labels == i
                thr = np.quantile(lum[sel], 0.95)
                extra.append((f"{name} highlight (top 5% of its pixels)", sel & (lum >= thr)))
                extra.append((f"{name} rest", sel & (lum < thr)))
        extra.append(("whole image", np.ones(labels.shape, bool)))
        # Where each renderer's 64-spp error comes from (share of the image MSE by region,
        # raw squared error against the dtracer reference, mean over the timed runs).
        share = {}
        for who in ("dtracer", "mitsuba"):
            e = np.mean([sq_err(read_rgb(mi, os.path.join(args.out, f"{scene}-{who[:2]}-{SPP}-{k + 1}.exr")),
                                d_ref) for k in range(len(r["runs"]))], axis=0)
            for name, mask in [(names[i], labels == i) for i in range(len(names))] + [
                    ("edges, misses", labels < 0)]:
                share.setdefault(name, {})[who] = float(e[mask].sum() / e.size)
            flat = np.sort(e.ravel())[::-1]
            share.setdefault("top 0.1% pixels", {})[who] = float(flat[:len(flat) // 1000].sum() / e.size)
        r["mse_by_region"] = share
        diff2 = float(np.mean(sq_err(m_ref, d_ref)))
        r["convention"] = {
            "rms_diff": diff2 ** 0.5,
            "rms_expected_from_noise": (ref_var + m_ref_var) ** 0.5,
            "excess_mse": diff2 - ref_var - m_ref_var,
            "mean_ratio": (m_ref.mean((0, 1)) / d_ref.mean((0, 1))).tolist(),
            "regions": region_stats(d_a, d_b, m_a, m_b, labels, names, extra),
        }
        # Edge pixels would show a camera or pixel-grid mismatch first: there the
        # difference must be noise, mean |dRGB|^2 = Var(ref_d) + Var(ref_m).
        noise = sq_err(d_a, d_b) / 4 + sq_err(m_a, m_b) / 4
        for key, mask in (("edge_pixels", labels < 0), ("interior_pixels", labels >= 0)):
            r["convention"][key] = {"pixels": int(mask.sum()),
                                    "mean_sq_diff": float(sq_err(m_ref, d_ref)[mask].mean()),
                                    "expected_from_noise": float(noise[mask].mean())}
        r["figure"] = save_figures(scene, args.images, d_ref, m_ref,
                                   read_rgb(mi, os.path.join(args.out, f"{scene}-dt-{SPP}-1.exr")),
                                   read_rgb(mi, os.path.join(args.out, f"{scene}-mi-{SPP}-1.exr")),
                                   RANGE.get(scene, 1.0), ref_var)
        results["scenes"][scene] = r
        old = {}
        rpath = os.path.join(args.out, "results.json")
        if os.path.exists(rpath):
            old = json.load(open(rpath))
        old.setdefault("scenes", {}).update(results["scenes"])
        old.update({k: v for k, v in results.items() if k != "scenes"})
        json.dump(old, open(rpath, "w"), indent=1)
        s = r["summary"]
        log(f"{scene}: dtracer {t_d:.3f} s mse {e_d:.4g} eff {s['dtracer']['efficiency']:.4g} | "
            f"Mitsuba {t_m:.3f} s mse {e_m:.4g} eff {s['mitsuba']['efficiency']:.4g} | "
            f"ratio {s['efficiency_ratio']:.3f}")
        c = r["convention"]
        log(f"  convention: rms diff {c['rms_diff']:.4g} (noise {c['rms_expected_from_noise']:.4g}),"
            f" mean ratio {np.round(c['mean_ratio'], 4)}")
        for name, v in r["mse_by_region"].items():
            log(f"    mse share {name:<34} dtracer {v['dtracer']:.3g}  Mitsuba {v['mitsuba']:.3g}")
        for reg in c["regions"]:
            log(f"    {reg['region']:<40} {reg['pixels']:6d} px ratio {np.round(reg['ratio'], 4)}"
                f" +- {np.round(reg['ratio_se'], 4)}")
    print(f"peer_compare: wrote {os.path.join(args.out, 'results.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
