#!/usr/bin/env python3
"""Renders a dtracer_export directory with Mitsuba 3 (the independent peer).

    python3 bench/peer/mitsuba_peer.py EXPORT_DIR OUT.exr --spp 64 --bounces 5 [--seed S]
                                  [--passes K] [--threads 1] [--variant llvm_ad_rgb]

EXPORT_DIR is what `build/dtracer_export SCENE.3ds CONFIG EXPORT_DIR W H` wrote:
one PLY per (material, emitter) group and scene.json, so that Mitsuba sees the
identical triangles dtracer loaded. The mapping follows shared/SCENE-CONVENTIONS.md:

  camera      perspective, fov_axis y (vertical fov), look_at(position, target, up),
              box rfilter, hdrfilm W x H rgb float32, independent sampler
  geometry    ply with face_normals (flat shading with the geometric normal)
  materials   diffuse (kd only)          -> twosided diffuse
              perfect mirror (r = 1)     -> conductor, material none
              modified Phong             -> the 'dtphong' Python BSDF below
              mixtures with r or t       -> blendbsdf / dielectric (not needed by the
                                            shared path-traced scenes; refused)
  area light  area emitter, radiance = exported L_e, front side only (Mitsuba's
              default); its surface reflects nothing (black diffuse)
  point light point, intensity = I
  transport   path, max_depth = B + 1, hide_emitters false

Prints one JSON line: render time (the render call only, forced with dr.eval),
JIT time (trace + codegen + LLVM backend from Dr.Jit's kernel history), and the
first pass's wall time. It exits 0 with a message when Mitsuba cannot be imported.
"""
import argparse
import glob
import json
import os
import sys
import time

import numpy as np


def find_libllvm():
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return
    for pattern in ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so*", "/usr/lib/llvm-19/lib/libLLVM*.so*",
                    "/usr/lib/*/libLLVM.so.19*", "/usr/lib/*/libLLVM-1[6-9].so*"):
        hits = sorted(glob.glob(pattern))
        if hits:
            os.environ["DRJIT_LIBLLVM_PATH"] = hits[0]
            return


def import_mitsuba(variant):
    find_libllvm()
    try:
        import drjit as dr
        import mitsuba as mi
        mi.set_variant(variant)
    except Exception as error:  # ImportError, or a variant whose backend does not load
        return None, None, error
    return dr, mi, None


def define_phong(dr, mi):
    """The modified Phong BRDF of the conventions as a Mitsuba BSDF:

        f_r(wi, wo) = kd/pi + ks (n+2)/(2 pi) max(0, cos alpha)^n,

    alpha between wo and the mirror direction of wi about the shading normal,
    two-sided (the normal is flipped to the side wi comes from). Sampling: the
    diffuse lobe by the cosine, the glossy lobe by cos^n alpha about the mirror
    direction (pdf (n+1)/(2 pi) cos^n alpha), picked with probabilities
    max(kd) : max(ks) (dtracer's event choice); pdf() is the mixture's density.
    """

    class DtPhong(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.kd = mi.Color3f(props["kd_r"], props["kd_g"], props["kd_b"])
            self.ks = mi.Color3f(props["ks_r"], props["ks_g"], props["ks_b"])
            self.n = mi.Float(max(props["exponent"], 0.0))
            md = max(props["kd_r"], props["kd_g"], props["kd_b"], 0.0)
            ms = max(props["ks_r"], props["ks_g"], props["ks_b"], 0.0)
            self.p_glossy = mi.Float(ms / (md + ms) if md + ms > 0 else 0.0)
            both = mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            diffuse = mi.BSDFFlags.DiffuseReflection | both
            glossy = mi.BSDFFlags.GlossyReflection | both
            self.m_components = [diffuse, glossy]
            self.m_flags = diffuse | glossy

        # --- helpers on local directions already flipped to the upper side ---
        def _one_minus_cos_alpha(self, wi, wo):
            r = mi.Vector3f(-wi.x, -wi.y, wi.z)  # mirror direction of wi
            d = wo - r
            return 0.5 * dr.squared_norm(d)  # chord form: keeps digits near alpha = 0

        def _cos_pow(self, omc, n):
            c = dr.maximum(1.0 - omc, 0.0)
            return dr.select(c > 0.0, dr.exp(n * dr.log(dr.maximum(c, 1e-30))), 0.0)

        def _f_cos(self, wi, wo):
            ok = (wi.z > 0.0) & (wo.z > 0.0)
            lobe = (self.n + 2.0) * (0.5 * dr.inv_pi) * self._cos_pow(self._one_minus_cos_alpha(wi, wo), self.n)
            f = self.kd * dr.inv_pi + self.ks * lobe
            return dr.select(ok, f * wo.z, 0.0)

        def _pdf(self, wi, wo):
            ok = (wi.z > 0.0) & (wo.z > 0.0)
            pd = wo.z * dr.inv_pi
            pg = (self.n + 1.0) * (0.5 * dr.inv_pi) * self._cos_pow(self._one_minus_cos_alpha(wi, wo), self.n)
            return dr.select(ok, (1.0 - self.p_glossy) * pd + self.p_glossy * pg, 0.0)

        @staticmethod
        def _side(si):
            return dr.select(mi.Frame3f.cos_theta(si.wi) < 0.0, -1.0, 1.0)

        # --- the BSDF interface ---
        def sample(self, ctx, si, sample1, sample2, active=True):
            s = self._side(si)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
            glossy = sample1 < self.p_glossy
            wo_d = mi.warp.square_to_cosine_hemisphere(sample2)
            cos_a = dr.exp(dr.log(dr.maximum(1.0 - sample2.x, 1e-30)) / (self.n + 1.0))
            sin_a = dr.safe_sqrt(1.0 - cos_a * cos_a)
            phi = 2.0 * dr.pi * sample2.y
            sp, cp = dr.sincos(phi)
            local = mi.Vector3f(sin_a * cp, sin_a * sp, cos_a)
            wo_g = mi.Frame3f(mi.Vector3f(-wi.x, -wi.y, wi.z)).to_world(local)
            wo = dr.select(glossy, wo_g, wo_d)
            pdf = self._pdf(wi, wo)
            value = self._f_cos(wi, wo)
            valid = active & (pdf > 0.0) & (wi.z > 0.0) & (wo.z > 0.0)
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = mi.Vector3f(wo.x, wo.y, wo.z * s)
            bs.pdf = dr.select(valid, pdf, 0.0)
            bs.eta = 1.0
            bs.sampled_type = dr.select(glossy, mi.UInt32(+mi.BSDFFlags.GlossyReflection),
                                        mi.UInt32(+mi.BSDFFlags.DiffuseReflection))
            bs.sampled_component = dr.select(glossy, mi.UInt32(1), mi.UInt32(0))
            return bs, dr.select(valid, value / dr.maximum(pdf, 1e-30), 0.0)

        def eval(self, ctx, si, wo, active=True):
            s = self._side(si)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
            return dr.select(active, self._f_cos(wi, mi.Vector3f(wo.x, wo.y, wo.z * s)), 0.0)

        def pdf(self, ctx, si, wo, active=True):
            s = self._side(si)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
            return dr.select(active, self._pdf(wi, mi.Vector3f(wo.x, wo.y, wo.z * s)), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            s = self._side(si)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
            w = mi.Vector3f(wo.x, wo.y, wo.z * s)
            return (dr.select(active, self._f_cos(wi, w), 0.0),
                    dr.select(active, self._pdf(wi, w), 0.0))

        def traverse(self, callback):
            pass

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return f"DtPhong[kd={self.kd}, ks={self.ks}, n={self.n}]"

    mi.register_bsdf("dtphong", lambda props: DtPhong(props))


def rgb(v):
    return {"type": "rgb", "value": [float(x) for x in v]}


def material_bsdf(m):
    kd, ks, r, t = m["kd"], m["ks"], m["reflection"], m["refraction"]
    black = lambda v: max(v) <= 0.0
    if t > 0.0 or (r > 0.0 and not (r >= 1.0 and black(kd) and black(ks))):
        raise ValueError(f"material {m['name']}: mirror/transmission mixtures are not mapped "
                         "(the shared path-traced scenes do not use them)")
    if r >= 1.0:
        return {"type": "conductor", "material": "none"}
    if black(ks):
        return {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": rgb(kd)}}
    return {"type": "dtphong", "kd_r": kd[0], "kd_g": kd[1], "kd_b": kd[2],
            "ks_r": ks[0], "ks_g": ks[1], "ks_b": ks[2], "exponent": float(m["exponent"])}


def scene_dict(mi, export_dir, spp, bounces, seed=0):
    with open(os.path.join(export_dir, "scene.json")) as f:
        desc = json.load(f)
    cam = desc["camera"]
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": int(bounces) + 1, "hide_emitters": False},
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",
            "fov": float(cam["vertical_fov"]),
            "near_clip": 1e-3,
            "far_clip": 1e7,
            "to_world": mi.ScalarTransform4f().look_at(origin=cam["position"], target=cam["target"],
                                                      up=cam["up"]),
            "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
            "film": {"type": "hdrfilm", "width": desc["width"], "height": desc["height"],
                     "pixel_format": "rgb", "component_format": "float32",
                     "rfilter": {"type": "box"}},
        },
    }
    for i, light in enumerate(desc["point_lights"]):
        scene[f"point{i}"] = {"type": "point", "position": light["position"],
                              "intensity": rgb(light["intensity"])}
    for i, mesh in enumerate(desc["meshes"]):
        shape = {"type": "ply", "filename": os.path.join(export_dir, mesh["file"]),
                 "face_normals": True}
        if "radiance" in mesh:
            shape["emitter"] = {"type": "area", "radiance": rgb(mesh["radiance"])}
            shape["bsdf"] = {"type": "diffuse", "reflectance": rgb([0, 0, 0])}
        else:
            shape["bsdf"] = material_bsdf(desc["materials"][mesh["material"]])
        scene[f"mesh{i}"] = shape
    return scene


def jit_seconds(dr, history):
    total = 0.0
    for k in history:
        total += k.get("codegen_time", 0.0) + k.get("backend_time", 0.0)
    return total / 1000.0  # ms -> s


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("export_dir")
    ap.add_argument("output", help=".exr (linear RGB) or .npy")
    ap.add_argument("--spp", type=int, default=64, help="samples per pixel per pass")
    ap.add_argument("--passes", type=int, default=1, help="independent passes averaged (seeds S, S+1, ...)")
    ap.add_argument("--bounces", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="Dr.Jit threads (1: no worker threads)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--warmup", action="store_true",
                    help="render one pass first (JIT compile) and time only the passes after it")
    args = ap.parse_args()

    dr, mi, error = import_mitsuba(args.variant)
    if mi is None:
        print(f"mitsuba_peer: skipped: Mitsuba 3 ({args.variant}) cannot be imported: {error}")
        return 0
    dr.set_thread_count(args.threads)
    mi.set_log_level(mi.LogLevel.Warn)
    define_phong(dr, mi)

    t0 = time.perf_counter()
    scene = mi.load_dict(scene_dict(mi, args.export_dir, args.spp, args.bounces, args.seed))
    load_s = time.perf_counter() - t0

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    warmup = None
    if args.warmup:
        dr.kernel_history()  # clear
        t = time.perf_counter()
        img = mi.render(scene, spp=args.spp, seed=args.seed + 1_000_003)
        dr.eval(img)
        dr.sync_thread()
        wall_s = time.perf_counter() - t
        hist = dr.kernel_history()
        warmup = {"wall_s": wall_s, "jit_s": jit_seconds(dr, hist),
                  "kernel_exec_s": sum(k.get("execution_time", 0.0) for k in hist) / 1000.0,
                  "cache_hits": sum(int(k.get("cache_hit", 0)) for k in hist
                                    if k["type"] == dr.KernelType.JIT)}
    acc = None
    wall = []
    cpu = []
    jit = []
    execs = []
    for p in range(args.passes):
        dr.kernel_history()  # clear
        t, c = time.perf_counter(), time.process_time()
        img = mi.render(scene, spp=args.spp, seed=args.seed + p)
        dr.eval(img)
        dr.sync_thread()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)  # all threads of the process: ~wall when single-threaded
        hist = dr.kernel_history()
        jit.append(jit_seconds(dr, hist))
        execs.append(sum(k.get("execution_time", 0.0) for k in hist) / 1000.0)
        a = np.array(img, dtype=np.float64)
        acc = a if acc is None else acc + a
    acc /= args.passes
    if args.output.endswith(".npy"):
        np.save(args.output, acc.astype(np.float32))
    else:
        # Bitmap.write deadlocks without worker threads (Mitsuba 3.9.1): untimed, so give it some.
        dr.set_thread_count(2)
        mi.Bitmap(acc.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(args.output)
        dr.set_thread_count(args.threads)
    print(json.dumps({"renderer": "mitsuba", "version": mi.__version__, "drjit": dr.__version__,
                      "variant": args.variant, "threads": dr.thread_count(), "spp": args.spp,
                      "passes": args.passes, "load_s": load_s, "warmup": warmup,
                      "render_wall_s": wall, "render_cpu_s": cpu, "jit_s": jit, "kernel_exec_s": execs,
                      "output": args.output}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
