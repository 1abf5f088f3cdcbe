#!/usr/bin/env python3
"""Plots of dtracer_accuracy's CSVs (thesis ch. 6 figures).

    python3 bench/accuracy/plot_accuracy.py DIR [DIR ...] [--images IMGDIR] [--data DATADIR]

Each DIR is a dtracer_accuracy --out directory (one scene each). Without
--images the PNGs go to the first DIR's plots/; with --data the CSVs of all
DIRs are concatenated into DATADIR/accuracy_*.csv (what docs/ keeps), and
--seeds SEED=DIR ... adds the equal-time rows of repeats with other seeds.

Figures: accuracy_fixed.png (RMSE vs spp, log-log, fitted slope),
accuracy_adaptive.png (RMSE vs average spp per method), accuracy_time.png and
accuracy_time_cpu.png (RMSE vs wall / CPU time), and for each scene with maps
accuracy_maps_<scene>.png (sample counts, adaptive error, equal-time fixed
error) plus accuracy_penumbra_<scene>.png (the same, cropped, with --crop).
Needs matplotlib and numpy (bench/accuracy/install-plot.sh).
"""
import argparse
import csv
import math
import os
import shutil
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

METHOD_STYLE = {
    "snr": dict(color="tab:blue", marker="o"),
    "contrast": dict(color="tab:orange", marker="s"),
    "halfbuffer": dict(color="tab:green", marker="^"),
    "interval": dict(color="tab:red", marker="D"),
}


DEFAULT_STOP_RANGE = 1024.0  # RenderParams::stop_range
LEGACY_STOP_RANGE = 1.0  # the stop judged at the display range, as before stop_range existed

# The default (interval at the default stop range), contrast and halfbuffer at
# the same stop range and snr at its previous default, 512, all at max 256
# (docs/accuracy.md §2).
DEFAULT_MAP_RUNS = ["interval-256-ci0.9999-s1024", "contrast-256-ci0.9999-s1024",
                    "snr-256-ci0.9999-s512", "halfbuffer-256-s1024"]


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(row, key):
    value = row.get(key, "")
    return float(value) if value not in ("", None) else float("nan")


def loglog_slope(xs, ys):
    lx, ly = np.log(np.asarray(xs)), np.log(np.asarray(ys))
    return np.polyfit(lx, ly, 1)[0]


def default_ci(row):
    ci = row.get("ci", "")
    return ci == "" or abs(float(ci) - 0.9999) < 1e-9


def default_setting(row):
    """The default CI level and stop range (what the server sends without flags)."""
    return default_ci(row) and abs(fnum(row, "stop_range") - DEFAULT_STOP_RANGE) < 1e-9


def setting_label(row):
    """Short label of a run's non-default settings: s<stop range>, ci<level>, m<max spp>."""
    parts = []
    if abs(fnum(row, "stop_range") - DEFAULT_STOP_RANGE) > 1e-9:
        parts.append(f"s{fnum(row, 'stop_range'):g}")
    ci = row.get("ci", "")
    if ci and abs(float(ci) - 0.9999) > 1e-9:
        parts.append(f"ci{float(ci):g}")
    if fnum(row, "max_spp") != 256:
        parts.append(f"m{fnum(row, 'max_spp'):g}")
    return ",".join(parts)


def scene_grid(n):
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 5.2 * rows), squeeze=False)
    return fig, [ax for row in axes for ax in row]


def plot_fixed(scenes, out):
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for name, data in scenes:
        rows = sorted(data["fixed"], key=lambda r: fnum(r, "spp"))
        if len(rows) < 2:
            continue
        spp = [fnum(r, "spp") for r in rows]
        rmse = [fnum(r, "rmse") for r in rows]
        slope = loglog_slope(spp, rmse)
        ax.loglog(spp, rmse, "o-", label=f"{name}: slope {slope:.3f}")
        guide = [rmse[0] * (s / spp[0]) ** -0.5 for s in spp]
        ax.loglog(spp, guide, ":", color="grey", linewidth=0.8)
    ax.set_xlabel("samples per pixel")
    ax.set_ylabel("RMSE (eq. 6.1, linear radiance)")
    ax.set_title("Fixed sampling: RMSE vs spp (dotted: slope -1/2)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "accuracy_fixed.png"), dpi=110)
    plt.close(fig)


def is_legacy(row):
    return default_ci(row) and abs(fnum(row, "stop_range") - LEGACY_STOP_RANGE) < 1e-9


def adaptive_series(rows):
    """Per method: default-setting runs and stop-range-1 runs, each sorted by max spp; the rest."""
    series, highlight, extras = {}, {}, []
    for r in rows:
        if default_setting(r):
            series.setdefault(r["method"], []).append(r)
        elif is_legacy(r):
            highlight.setdefault(r["method"], []).append(r)
        else:
            extras.append(r)
    for group in (series, highlight):
        for m in group:
            group[m].sort(key=lambda r: fnum(r, "max_spp"))
    return series, highlight, extras


def plot_vs(scenes, out, x_fixed, x_adaptive, xlabel, filename, title):
    fig, axes = scene_grid(len(scenes))
    for ax, (name, data) in zip(axes, scenes):
        fixed = sorted(data["fixed"], key=lambda r: fnum(r, "spp"))
        if fixed:
            ax.loglog([fnum(r, x_fixed) for r in fixed], [fnum(r, "rmse") for r in fixed], "k.-",
                      linewidth=2, label="fixed (off), 1..256 spp")
        series, highlight, extras = adaptive_series(data["adaptive"])
        for method, rows in series.items():
            style = METHOD_STYLE.get(method, {})
            setting = (f"stop range {DEFAULT_STOP_RANGE:g}" if method == "halfbuffer"
                       else f"ci 0.9999, stop range {DEFAULT_STOP_RANGE:g}")
            ax.loglog([fnum(r, x_adaptive) for r in rows], [fnum(r, "rmse") for r in rows], "-",
                      label=f"{method} ({setting}), max " +
                      "/".join(r["max_spp"] for r in rows), **style)
        for method, rows in highlight.items():
            style = METHOD_STYLE.get(method, {})
            ax.loglog([fnum(r, x_adaptive) for r in rows], [fnum(r, "rmse") for r in rows], "--",
                      markersize=8, label=f"{method}, stop range {LEGACY_STOP_RANGE:g}, max " +
                      "/".join(r["max_spp"] for r in rows), **style)
        labelled = set()
        for r in extras:
            style = dict(METHOD_STYLE.get(r["method"], {}))
            style["markerfacecolor"] = "none"
            style["markersize"] = 5
            key = r["method"]
            x, y = fnum(r, x_adaptive), fnum(r, "rmse")
            ax.loglog([x], [y], linestyle="none", alpha=0.8,
                      label=None if key in labelled else f"{key}, other ci/stop range",
                      **style)
            ax.annotate(setting_label(r), (x, y), textcoords="offset points", xytext=(3, 2),
                        fontsize=5.5, color=style.get("color", "k"))
            labelled.add(key)
        ax.set_title(f"{name}")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("RMSE")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, loc="lower left")
    for ax in axes[len(scenes):]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(os.path.join(out, filename), dpi=110)
    plt.close(fig)


def load_map(dirname, run, kind):
    path = os.path.join(dirname, "maps", f"{run}-{kind}.npy")
    return np.load(path) if os.path.exists(path) else None


def plot_maps(name, dirname, data, out, crop, runs, data_out):
    equal = [r for r in data["equal"] if not runs or r["run_id"] in runs]
    if not equal:
        return
    order = ["interval", "snr", "contrast", "halfbuffer"]
    equal.sort(key=lambda r: (not default_setting(r),
                              order.index(r["method"]) if r["method"] in order else 9,
                              fnum(r, "stop_range"), fnum(r, "max_spp")))
    rows = []
    for r in equal:
        run = r["run_id"]
        spp = load_map(dirname, run, "spp")
        err = load_map(dirname, run, "err")
        ferr = load_map(dirname, f"equal-{run}-fixed", "err")
        if spp is None or err is None or ferr is None:
            continue
        rows.append((r, spp, err, ferr))
    if not rows:
        return
    if crop:
        x0, y0, x1, y1 = crop
        with open(os.path.join(data_out, f"accuracy_penumbra_{name}.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["scene", "run_id", "crop", "image", "avg_spp", "rmse", "p999", "max"])
            for r, spp, err, ferr in rows:
                for label, e, n in (("adaptive", err, spp), ("fixed", ferr, None)):
                    e = e[y0:y1, x0:x1]
                    avg = float(np.mean(n[y0:y1, x0:x1])) if n is not None else fnum(r, "fixed_spp")
                    w.writerow([name, r["run_id"], f"{x0},{y0},{x1},{y1}", label, f"{avg:.1f}",
                                f"{math.sqrt(float(np.mean(e.astype(np.float64) ** 2))):.5f}",
                                f"{float(np.percentile(e, 99.9)):.4f}", f"{float(e.max()):.4f}"])
    errors = np.concatenate([np.ravel(x[2]) for x in rows] + [np.ravel(x[3]) for x in rows])
    vmax = float(np.percentile(errors, 99.9))
    vmin = max(vmax * 1e-3, 1e-4)
    for suffix, window in (("maps", None), ("penumbra", crop)):
        if suffix == "penumbra" and window is None:
            continue
        h, w = rows[0][1].shape if window is None else (window[3] - window[1], window[2] - window[0])
        panel = 4.6
        fig, axes = plt.subplots(len(rows), 3, figsize=(3 * panel, len(rows) * (panel * h / w + 0.7)),
                                 squeeze=False)
        for i, (r, spp, err, ferr) in enumerate(rows):
            if window:
                x0, y0, x1, y1 = window
                spp, err, ferr = spp[y0:y1, x0:x1], err[y0:y1, x0:x1], ferr[y0:y1, x0:x1]
            ax = axes[i][0]
            im = ax.imshow(spp, cmap="viridis", vmin=0, vmax=fnum(r, "max_spp"),
                           interpolation="nearest")
            extra = setting_label(r)
            ax.set_title(f"{r['method']} max {r['max_spp']}{' ' + extra if extra else ''}: "
                         f"spp (avg {fnum(r, 'adaptive_avg_spp'):.1f})", fontsize=8)
            fig.colorbar(im, ax=ax, fraction=0.046)
            for j, (image, label) in enumerate(
                    ((err, f"{r['method']} |dRGB| (RMSE {fnum(r, 'adaptive_rmse'):.4f}, "
                           f"p99.9 {fnum(r, 'adaptive_p999'):.3f})"),
                     (ferr, f"fixed {r['fixed_spp']} spp, equal CPU (RMSE "
                            f"{fnum(r, 'fixed_rmse'):.4f}, p99.9 {fnum(r, 'fixed_p999'):.3f})"))):
                ax = axes[i][j + 1]
                im = ax.imshow(np.clip(image, vmin, None), cmap="inferno",
                               norm=LogNorm(vmin=vmin, vmax=vmax), interpolation="nearest")
                ax.set_title(label, fontsize=8)
                fig.colorbar(im, ax=ax, fraction=0.046)
            for ax in axes[i]:
                ax.set_xticks([])
                ax.set_yticks([])
        where = "" if window is None else f" (crop x {window[0]}..{window[2]}, y {window[1]}..{window[3]})"
        fig.suptitle(f"{name}: per-pixel sample counts and error |dRGB| (log colour){where}")
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"accuracy_{suffix}_{name}.png"), dpi=80)
        plt.close(fig)


def concatenate(dirs, out):
    os.makedirs(out, exist_ok=True)
    for table in ("fixed", "adaptive", "time", "equal_time", "stop_cost"):
        header, rows = None, []
        for d in dirs:
            path = os.path.join(d, f"accuracy_{table}.csv")
            if not os.path.exists(path):
                continue
            with open(path, newline="") as f:
                reader = csv.reader(f)
                h = next(reader)
                if table == "stop_cost" and "scene" not in h:
                    h = ["scene"] + h
                    body = [[os.path.basename(os.path.normpath(d))] + row for row in reader]
                else:
                    body = list(reader)
                header = header or h
                rows += body
        if header:
            with open(os.path.join(out, f"accuracy_{table}.csv"), "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(header)
                w.writerows(rows)


def seed_table(items, out):
    """Concatenates the equal-time rows of SEED=DIR items, with a seed column."""
    header, rows = None, []
    for item in items:
        seed, d = item.split("=", 1)
        path = os.path.join(d, "accuracy_equal_time.csv")
        if not os.path.exists(path):
            continue
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = ["seed"] + next(reader)
            rows += [[seed] + row for row in reader]
    if header:
        with open(os.path.join(out, "accuracy_equal_time_seeds.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(rows)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dirs", nargs="+")
    parser.add_argument("--images", help="where the PNGs go (default: first DIR/plots)")
    parser.add_argument("--data", help="concatenate the CSVs of all DIRs here")
    parser.add_argument("--crop", default="cornell:30,150,290,240;cornell-mirror:30,150,290,240",
                        help="SCENE:x0,y0,x1,y1 penumbra crops, ';'-separated")
    parser.add_argument("--seeds", nargs="*", default=[], metavar="SEED=DIR",
                        help="--out directories rendered with --seed SEED: their equal-time rows "
                             "go to DATADIR/accuracy_equal_time_seeds.csv (needs --data)")
    parser.add_argument("--map-runs", default=",".join(DEFAULT_MAP_RUNS),
                        help="run ids of the equal-time runs shown in the maps ('' for all)")
    args = parser.parse_args()
    out = args.images or os.path.join(args.dirs[0], "plots")
    os.makedirs(out, exist_ok=True)
    if args.data:
        os.makedirs(args.data, exist_ok=True)
    crops = {}
    for item in filter(None, args.crop.split(";")):
        scene, box = item.split(":")
        crops[scene] = tuple(int(v) for v in box.split(","))
    scenes = []
    for d in args.dirs:
        data = {t: read_csv(os.path.join(d, f"accuracy_{t}.csv"))
                for t in ("fixed", "adaptive", "time", "equal_time")}
        data["equal"] = data.pop("equal_time")
        names = {r["scene"] for t in ("fixed", "adaptive") for r in data[t]}
        name = sorted(names)[0] if names else os.path.basename(os.path.normpath(d))
        scenes.append((name, data))
    plot_fixed(scenes, out)
    if any(data["adaptive"] for _, data in scenes):
        plot_vs(scenes, out, "avg_spp", "avg_spp", "average samples per pixel",
                "accuracy_adaptive.png", "RMSE vs average spp (equal samples)")
        plot_vs(scenes, out, "wall_s", "wall_s", "wall time of the render (s)",
                "accuracy_time.png", "RMSE vs wall time (shared 2-core machine)")
        plot_vs(scenes, out, "cpu_s", "cpu_s", "CPU time of the render (s)",
                "accuracy_time_cpu.png", "RMSE vs CPU time")
    for (name, data), d in zip(scenes, args.dirs):
        plot_maps(name, d, data, out, crops.get(name), set(filter(None, args.map_runs.split(","))),
                  args.data or d)
        reference = os.path.join(d, "reference.png")
        if os.path.exists(reference):
            shutil.copyfile(reference, os.path.join(out, f"accuracy_reference_{name}.png"))
    if args.data:
        concatenate(args.dirs, args.data)
        seed_table(args.seeds, args.data)
    print(f"plot_accuracy: wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
