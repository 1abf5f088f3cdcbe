#!/usr/bin/env python3
"""Renders a dtracer_export directory with Mitsuba 3 (the independent peer).

    python3 bench/peer/mitsuba_peer.py EXPORT_DIR OUT.exr --spp 64 --bounces 5 [--seed S]
                                  [--sampler independent|stratified|multijitter|orthogonal|ldsampler]
                                  [--passes K] [--threads 1] [--variant llvm_ad_rgb]
    python3 bench/peer/mitsuba_peer.py EXPORT_DIR OUT_DIR --time ldsampler:64 orthogonal:49 ...
                                  --seeds 1 2 3 [--threads 1]     # timed renders (time_samplers)

EXPORT_DIR is what `build/dtracer_export SCENE.3ds [CONFIG] EXPORT_DIR W H` wrote: one PLY
per group of faces (material, emitter, flat or smooth, textured or not) with per-corner
vertices, the decoded texels, and scene.json, so that Mitsuba sees the scene dtracer's
client holds. The mapping follows SCENE-CONVENTIONS.md:

  camera      perspective, fov_axis y (vertical fov), look_at(position, target, up),
              box rfilter, hdrfilm W x H rgb float32; sampler from --sampler
  geometry    ply; flat groups with face_normals (the geometric normal), smooth groups
              with the exported corner normals (interpolated, normalised: dtracer's
              shading normal), textured groups with the exported UVs
  textures    kd x texel: a bitmap texture made from kd times dtracer's decoded linear
              texels (float32, no sRGB step: raw), bilinear, repeat, rows flipped so
              that v = 0 is the bottom row (Dr.Jit puts the tensor's row 0 at v = 0)
  materials   diffuse (ks = 0)            -> twosided diffuse
              perfect mirror (r = 1)      -> conductor, material none
              modified Phong              -> the 'dtphong' Python BSDF below
              mixtures with r or t        -> refused (see unsupported())
  area light  area emitter, radiance = exported L_e, front side only (Mitsuba's
              default); its surface reflects nothing (black diffuse)
  point light point, intensity = I
  transport   path, max_depth = B + 1, hide_emitters false

What the bridge cannot reproduce it refuses (exit status 3, a message naming the
feature): it never renders a different scene without a word.

Prints one JSON line: each pass's render time (the render call only, forced with
dr.eval), wall and CPU. With --time it renders every SAMPLER:SPP for every seed from
one loaded scene, single-threaded by default, and prints one JSON line per render (its
CPU and wall time, the JIT time from Dr.Jit's kernel history, the image as .npy); the
first render of each configuration compiles its kernels and is marked "first". It
exits 0 with a message when Mitsuba cannot be imported.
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


SAMPLERS = ("independent", "stratified", "multijitter", "orthogonal", "ldsampler")


def is_prime(n):
    return n >= 2 and all(n % d for d in range(2, int(n ** 0.5) + 1))


def sampler_spp(sampler, spp):
    """The sample count `sampler` takes that is nearest to spp, or None when it takes
    none near enough: orthogonal takes squares of primes only (64 -> 49, 256 -> 289),
    ldsampler powers of 4 only (it rounds up: 4^k or nothing)."""
    if sampler == "orthogonal":
        roots = [p for p in range(2, 2 * int(spp ** 0.5) + 3) if is_prime(p)]
        return min((p * p for p in roots), key=lambda n: (abs(n - spp), n))
    if sampler == "ldsampler":
        k = round(np.log(spp) / np.log(4))
        return spp if 4 ** k == spp else None
    return spp

# dtracer's texture lookup (core/render/texture.cpp), as dtracer_export states it:
# the bridge knows how to reproduce this one and refuses any other.
TEXTURE_LOOKUP = {"filter": "bilinear", "wrap": "repeat",
                  "rows": "top first, v = 0 at the bottom row", "texels": "linear rgb float32"}


class Unsupported(Exception):
    """A feature of the exported scene that the Mitsuba scene would not reproduce."""


def define_phong(dr, mi):
    """The modified Phong BRDF of the conventions as a Mitsuba BSDF:

        f_r(wi, wo) = kd/pi + ks (n+2)/(2 pi) max(0, cos alpha)^n,

    alpha between wo and the mirror direction of wi about the shading normal,
    two-sided (the normal is flipped to the side wi comes from). kd is a texture
    (a constant rgb or the kd x texel bitmap). Sampling: the diffuse lobe by the
    cosine, the glossy lobe by cos^n alpha about the mirror direction (pdf
    (n+1)/(2 pi) cos^n alpha), picked with probabilities max(kd) : max(ks) at the
    hit (dtracer's event choice); pdf() is the mixture's density.
    """

    class DtPhong(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            kd = props["kd"]  # a texture object, or a colour for an rgb value
            self.kd = kd if isinstance(kd, mi.Texture) else None
            self.kd_value = None if self.kd else mi.Color3f(kd[0], kd[1], kd[2])
            self.ks = mi.Color3f(props["ks_r"], props["ks_g"], props["ks_b"])
            self.n = mi.Float(max(props["exponent"], 0.0))
            self.max_ks = mi.Float(max(props["ks_r"], props["ks_g"], props["ks_b"], 0.0))
            both = mi.BSDFFlags.FrontSide | mi.BSDFFlags.BackSide
            diffuse = mi.BSDFFlags.DiffuseReflection | both
            glossy = mi.BSDFFlags.GlossyReflection | both
            self.m_components = [diffuse, glossy]
            self.m_flags = diffuse | glossy

        # --- helpers on local directions already flipped to the upper side ---
        def _kd_p_glossy(self, si, active):
            kd = self.kd.eval(si, active) if self.kd else self.kd_value
            md = dr.maximum(dr.maximum(dr.maximum(kd.x, kd.y), kd.z), 0.0)
            total = md + self.max_ks
            return kd, dr.select(total > 0.0, self.max_ks / total, 0.0)

        def _one_minus_cos_alpha(self, wi, wo):
            r = mi.Vector3f(-wi.x, -wi.y, wi.z)  # mirror direction of wi
            d = wo - r
            return 0.5 * dr.squared_norm(d)  # chord form: keeps digits near alpha = 0

        def _cos_pow(self, omc, n):
            c = dr.maximum(1.0 - omc, 0.0)
            return dr.select(c > 0.0, dr.exp(n * dr.log(dr.maximum(c, 1e-30))), 0.0)

        def _f_cos(self, kd, wi, wo):
            ok = (wi.z > 0.0) & (wo.z > 0.0)
            lobe = (self.n + 2.0) * (0.5 * dr.inv_pi) * self._cos_pow(self._one_minus_cos_alpha(wi, wo), self.n)
            f = kd * dr.inv_pi + self.ks * lobe
            return dr.select(ok, f * wo.z, 0.0)

        def _pdf(self, p_glossy, wi, wo):
            ok = (wi.z > 0.0) & (wo.z > 0.0)
            pd = wo.z * dr.inv_pi
            pg = (self.n + 1.0) * (0.5 * dr.inv_pi) * self._cos_pow(self._one_minus_cos_alpha(wi, wo), self.n)
            return dr.select(ok, (1.0 - p_glossy) * pd + p_glossy * pg, 0.0)

        @staticmethod
        def _side(si):
            return dr.select(mi.Frame3f.cos_theta(si.wi) < 0.0, -1.0, 1.0)

        # --- the BSDF interface ---
        def sample(self, ctx, si, sample1, sample2, active=True):
            s = self._side(si)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
            kd, p_glossy = self._kd_p_glossy(si, active)
            glossy = sample1 < p_glossy
            wo_d = mi.warp.square_to_cosine_hemisphere(sample2)
            cos_a = dr.exp(dr.log(dr.maximum(1.0 - sample2.x, 1e-30)) / (self.n + 1.0))
            sin_a = dr.safe_sqrt(1.0 - cos_a * cos_a)
            phi = 2.0 * dr.pi * sample2.y
            sp, cp = dr.sincos(phi)
            local = mi.Vector3f(sin_a * cp, sin_a * sp, cos_a)
            wo_g = mi.Frame3f(mi.Vector3f(-wi.x, -wi.y, wi.z)).to_world(local)
            wo = dr.select(glossy, wo_g, wo_d)
            pdf = self._pdf(p_glossy, wi, wo)
            value = self._f_cos(kd, wi, wo)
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
            kd, _ = self._kd_p_glossy(si, active)
            return dr.select(active, self._f_cos(kd, wi, mi.Vector3f(wo.x, wo.y, wo.z * s)), 0.0)

        def pdf(self, ctx, si, wo, active=True):
            s = self._side(si)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
            _, p_glossy = self._kd_p_glossy(si, active)
            return dr.select(active, self._pdf(p_glossy, wi, mi.Vector3f(wo.x, wo.y, wo.z * s)), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            s = self._side(si)
            wi = mi.Vector3f(si.wi.x, si.wi.y, si.wi.z * s)
            w = mi.Vector3f(wo.x, wo.y, wo.z * s)
            kd, p_glossy = self._kd_p_glossy(si, active)
            return (dr.select(active, self._f_cos(kd, wi, w), 0.0),
                    dr.select(active, self._pdf(p_glossy, wi, w), 0.0))

        def eval_diffuse_reflectance(self, si, active=True):
            return self._kd_p_glossy(si, active)[0]

        def traverse(self, callback):
            pass

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return f"DtPhong[kd={self.kd or self.kd_value}, ks={self.ks}, n={self.n}]"

    mi.register_bsdf("dtphong", lambda props: DtPhong(props))
    define_phong.done = True


def mis_weight(a, b):
    """The power heuristic, 0 where it is not finite (as Mitsuba's path integrator)."""
    a2 = a * a
    w = a2 / (a2 + b * b)
    return dr.select(dr.isfinite(w), w, 0.0)


def define_dtpath(dr, mi):
    """Mitsuba's `path` integrator (emitter sampling and BSDF sampling combined by the
    power heuristic, B + 1 = max_depth) with dtracer's ray offsets instead of
    Mitsuba's: a new ray starts 2^-18 x the largest |coordinate| of the hit triangle's
    vertices off the surface (kRelativeOffset, core/render/surface.h), on the side of
    its direction, and a shadow ray ends 2^-20 short of a point light or
    4 x offset / (|d| cos) short of an area light point (shadow_ray_end,
    core/render/area_lights.h). Mitsuba's own offset, (1 + max|p|) x 8.9e-5, is about
    25 times larger: on sponza it moves the sun's shadow edges and the terminators of
    the smooth arches (+0.4 % direct light at B = 1), a difference of ray-tracing
    robustness, not of the scene. No Russian roulette: with max_depth = B + 1 <= 6 the
    stock integrator plays none before its last vertex either (rr_depth 5)."""

    # dr.syntax recompiles sample() against the module's globals, not this closure.
    globals().update(dr=dr, mi=mi)

    class DtPath(mi.SamplingIntegrator):
        def __init__(self, props):
            mi.SamplingIntegrator.__init__(self, props)
            self.max_depth = props.get("max_depth", 6)

        @staticmethod
        def offset(si, active):
            mesh = mi.MeshPtr(si.shape)
            f = mesh.face_indices(si.prim_index, active)
            m = dr.zeros(mi.Float, dr.width(si.t))
            for k in range(3):
                v = mesh.vertex_position(f[k], active)
                m = dr.maximum(m, dr.maximum(dr.maximum(dr.abs(v.x), dr.abs(v.y)), dr.abs(v.z)))
            return m * 2.0 ** -18

        @dr.syntax
        def sample(self, scene, sampler, ray_, medium=None, active=True):
            ctx = mi.BSDFContext()
            ray = mi.Ray3f(ray_)
            L = mi.Spectrum(0.0)
            beta = mi.Spectrum(1.0)
            depth = mi.UInt32(0)
            valid_ray = mi.Bool(False)
            prev_si = dr.zeros(mi.Interaction3f)
            prev_bsdf_pdf = mi.Float(1.0)
            prev_bsdf_delta = mi.Bool(True)
            active = mi.Bool(active)
            while dr.hint(active, max_iterations=self.max_depth + 1, label="dtpath"):
                si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=(depth == 0))
                # An emitter the ray hits, weighed against emitter sampling at prev_si.
                ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
                em_pdf = scene.pdf_emitter_direction(prev_si, ds, ~prev_bsdf_delta)
                mis_bsdf = dr.select(prev_bsdf_delta, 1.0, mis_weight(prev_bsdf_pdf, em_pdf))
                L += beta * mis_bsdf * ds.emitter.eval(si, prev_bsdf_pdf > 0.0)
                valid_ray |= active & si.is_valid()
                active_next = active & si.is_valid() & (depth + 1 < self.max_depth)
                bsdf = si.bsdf(ray)
                eps = self.offset(si, active_next)
                # Emitter sampling with dtracer's shadow ray.
                active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
                ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), False, active_em)
                active_em &= ds.pdf != 0.0
                side = dr.select(dr.dot(ds.d, si.n) >= 0.0, 1.0, -1.0)
                origin = si.p + si.n * (side * eps)
                to_light = ds.p - origin
                length = dr.norm(to_light)
                light_eps = 2.0 ** -18 * dr.maximum(dr.maximum(dr.abs(ds.p.x), dr.abs(ds.p.y)), dr.abs(ds.p.z))
                cos_light = dr.maximum(dr.abs(dr.dot(ds.n, to_light)) / dr.maximum(length, 1e-30), 1e-6)
                end = dr.select(ds.delta, 1.0 - 2.0 ** -20,
                                dr.clip(1.0 - 4.0 * light_eps / (dr.maximum(length, 1e-30) * cos_light),
                                        0.0, 1.0 - 2.0 ** -20))
                blocked = scene.ray_test(mi.Ray3f(mi.Ray3f(origin, to_light), end), active_em)
                wo = si.to_local(ds.d)
                bsdf_val, bsdf_pdf = bsdf.eval_pdf(ctx, si, wo, active_em)
                mis_em = dr.select(ds.delta, 1.0, mis_weight(ds.pdf, bsdf_pdf))
                L[active_em & ~blocked] += beta * mis_em * bsdf_val * em_weight
                # BSDF sampling, the new ray off the side it leaves by.
                bs, weight = bsdf.sample(ctx, si, sampler.next_1d(), sampler.next_2d(), active_next)
                d = si.to_world(bs.wo)
                side = dr.select(dr.dot(d, si.n) >= 0.0, 1.0, -1.0)
                ray = mi.Ray3f(si.p + si.n * (side * eps), d)
                beta *= weight
                prev_si = mi.Interaction3f(si)
                prev_bsdf_pdf = bs.pdf
                prev_bsdf_delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
                depth[si.is_valid()] += 1
                active = active_next & (dr.max(beta) != 0.0)
            return L, valid_ray, []

        def aov_names(self):
            return []

        def to_string(self):
            return f"DtPath[max_depth={self.max_depth}]"

    mi.register_integrator("dtpath", lambda props: DtPath(props))
    define_dtpath.done = True


def rgb(v):
    return {"type": "rgb", "value": [float(x) for x in v]}


def read_export(export_dir):
    """scene.json with each texture's texels (H x W x 3 float32, top row first)."""
    with open(os.path.join(export_dir, "scene.json")) as f:
        desc = json.load(f)
    if "textures" not in desc or "texture_lookup" not in desc:
        raise Unsupported(f"{export_dir}: an export without textures and texture_lookup "
                          "(written by an older dtracer_export): export the scene again")
    if desc["texture_lookup"] != TEXTURE_LOOKUP:
        raise Unsupported(f"texture lookup {desc['texture_lookup']}: the bridge reproduces only "
                          f"{TEXTURE_LOOKUP}")
    for t in desc["textures"]:
        texels = np.fromfile(os.path.join(export_dir, t["file"]), dtype="<f4")
        if texels.size != t["width"] * t["height"] * 3:
            raise Unsupported(f"texture {t['source']}: {t['file']} holds {texels.size} floats, "
                              f"not {t['width']} x {t['height']} x 3")
        t["texels"] = texels.reshape(t["height"], t["width"], 3)
    return desc


def unsupported(m):
    """Why material m cannot be mapped, or None. Mitsuba has no fixed-fraction blend of a
    mirror or a dielectric with the Phong part that matches the conventions' (1 - r - t)
    weighting and its event choice; the scenes compared need none."""
    kd, ks, r, t = m["kd"], m["ks"], m["reflection"], m["refraction"]
    black = lambda v: max(v) <= 0.0
    if t > 0.0:
        return f"transmission t = {t}"
    if r > 0.0 and not (r >= 1.0 and black(kd) and black(ks) and m["texture"] < 0):
        return f"mirror fraction r = {r} mixed with a Phong part"
    return None


def kd_texture(mi, m, desc):
    """kd (x the texel, for a textured material) as a Mitsuba texture."""
    if m["texture"] < 0:
        return rgb(m["kd"])
    t = desc["textures"][m["texture"]]
    if t["width"] < 2 or t["height"] < 2:
        raise Unsupported(f"material {m['name']}: texture {t['source']} of {t['width']} x "
                          f"{t['height']} texels (Mitsuba's bitmap resamples maps under 2 x 2)")
    # Rows flipped: Dr.Jit's texture puts row 0 at v = 0, dtracer's images start at the top.
    data = (t["texels"][::-1] * np.asarray(m["kd"], np.float32)).astype(np.float32)
    return {"type": "bitmap", "data": mi.TensorXf(np.ascontiguousarray(data)), "raw": True,
            "filter_type": "bilinear", "wrap_mode": "repeat"}


def material_bsdf(mi, m, desc, textured):
    """The Mitsuba BSDF of material m; textured: the faces look up its texture."""
    why = unsupported(m)
    if why:
        raise Unsupported(f"material {m['name']}: {why}")
    ks = m["ks"]
    if m["reflection"] >= 1.0:
        return {"type": "conductor", "material": "none"}
    kd = kd_texture(mi, m, desc) if textured else rgb(m["kd"])
    if max(ks) <= 0.0:
        return {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": kd}}
    return {"type": "dtphong", "kd": kd, "ks_r": ks[0], "ks_g": ks[1], "ks_b": ks[2],
            "exponent": float(m["exponent"])}


def scene_dict(mi, export_dir, spp, bounces, seed=0, sampler="independent", integrator="path"):
    """The Mitsuba scene of an export. Raises Unsupported for what it would not reproduce.
    integrator: Mitsuba's `path`, or `dtpath` (the same with dtracer's ray offsets)."""
    if sampler not in SAMPLERS:
        raise ValueError(f"sampler {sampler}: one of {', '.join(SAMPLERS)}")
    desc = read_export(export_dir)
    import drjit as dr
    if not getattr(define_phong, "done", False):
        define_phong(dr, mi)
    if integrator == "dtpath" and not getattr(define_dtpath, "done", False):
        define_dtpath(dr, mi)
    cam = desc["camera"]
    scene = {
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": int(bounces) + 1}
        | ({"hide_emitters": False} if integrator == "path" else {}),
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",
            "fov": float(cam["vertical_fov"]),
            "near_clip": 1e-3,
            "far_clip": 1e7,
            "to_world": mi.ScalarTransform4f().look_at(origin=cam["position"], target=cam["target"],
                                                      up=cam["up"]),
            "sampler": {"type": sampler, "sample_count": int(spp), "seed": int(seed)},
            "film": {"type": "hdrfilm", "width": desc["width"], "height": desc["height"],
                     "pixel_format": "rgb", "component_format": "float32",
                     "rfilter": {"type": "box"}},
        },
    }
    for i, light in enumerate(desc["point_lights"]):
        scene[f"point{i}"] = {"type": "point", "position": light["position"],
                              "intensity": rgb(light["intensity"])}
    bsdfs = {}  # one instance per (material, textured): a texture is built once
    for i, mesh in enumerate(desc["meshes"]):
        shape = {"type": "ply", "filename": os.path.join(export_dir, mesh["file"]),
                 "face_normals": not mesh["smooth"]}
        if "radiance" in mesh:
            shape["emitter"] = {"type": "area", "radiance": rgb(mesh["radiance"])}
            shape["bsdf"] = {"type": "diffuse", "reflectance": rgb([0, 0, 0])}
        else:
            key = (mesh["material"], mesh["textured"])
            if key not in bsdfs:
                bsdfs[key] = mi.load_dict(material_bsdf(mi, desc["materials"][mesh["material"]], desc,
                                                        mesh["textured"]))
            shape["bsdf"] = bsdfs[key]
        scene[f"mesh{i}"] = shape
    return scene


def jit_seconds(dr, history):
    total = 0.0
    for k in history:
        total += k.get("codegen_time", 0.0) + k.get("backend_time", 0.0)
    return total / 1000.0  # ms -> s


def render_once(dr, mi, scene, sensor, spp, seed):
    """One render call, forced and finished: (image, wall s, CPU s of the process, JIT s,
    kernel execution s). With one thread the CPU time is the main thread's."""
    dr.kernel_history()  # clear
    t, c = time.perf_counter(), time.process_time()
    img = mi.render(scene, sensor=sensor, spp=spp, seed=seed)
    dr.eval(img)
    dr.sync_thread()
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    hist = dr.kernel_history()
    return (np.array(img, dtype=np.float32), wall, cpu, jit_seconds(dr, hist),
            sum(k.get("execution_time", 0.0) for k in hist) / 1000.0)


def sensor_with(mi, desc_scene, sampler, spp, seed):
    """The scene's sensor with another sampler (the geometry is loaded once)."""
    sensor = dict(desc_scene["sensor"])
    sensor["sampler"] = {"type": sampler, "sample_count": int(spp), "seed": int(seed)}
    return mi.load_dict(sensor)


def time_samplers(dr, mi, args):
    """--time: every SAMPLER:SPP of args.time for every seed, from one loaded scene. The
    first render of a configuration compiles its kernels (Dr.Jit's JIT); its image
    counts, its time does not ("first": true). The other seeds run in rounds over the
    configurations, so that a change of the machine's load hits them alike. Images go
    to OUTPUT/SAMPLER-SPP-SEED.npy; one JSON line per render."""
    configs = []
    for item in args.time:
        sampler, _, spp = item.partition(":")
        if sampler not in SAMPLERS or not spp.isdigit():
            raise SystemExit(f"mitsuba_peer: --time {item}: SAMPLER:SPP, SAMPLER one of {', '.join(SAMPLERS)}")
        configs.append((sampler, int(spp)))
    d = scene_dict(mi, args.export_dir, configs[0][1], args.bounces, 0, configs[0][0], args.integrator)
    scene = mi.load_dict(d)
    os.makedirs(args.output, exist_ok=True)
    sensors = {}
    for sampler, spp in configs:
        sensors[sampler, spp] = sensor_with(mi, d, sampler, spp, 0)
        used = sensors[sampler, spp].sampler().sample_count()
        if used != spp:
            raise Unsupported(f"the {sampler} sampler takes {used} spp, not {spp}")
    order = [(c, args.seeds[0], True) for c in configs]
    order += [(c, seed, False) for seed in args.seeds[1:] for c in configs]
    for (sampler, spp), seed, first in order:
        img, wall, cpu, jit, execs = render_once(dr, mi, scene, sensors[sampler, spp], spp, seed)
        path = os.path.join(args.output, f"{sampler}-{spp}-{seed}.npy")
        np.save(path, img)
        print(json.dumps({"sampler": sampler, "spp": spp, "seed": seed, "first": first, "wall_s": wall,
                          "cpu_s": cpu, "jit_s": jit, "kernel_exec_s": execs, "image": path,
                          "load": os.getloadavg()[0]}), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("export_dir")
    ap.add_argument("output", help=".exr (linear RGB) or .npy; with --time a directory")
    ap.add_argument("--spp", type=int, default=64, help="samples per pixel per pass")
    ap.add_argument("--passes", type=int, default=1, help="independent passes averaged (seeds S, S+1, ...)")
    ap.add_argument("--bounces", type=int, default=5)
    ap.add_argument("--integrator", default="path", choices=("path", "dtpath"),
                    help="Mitsuba's path tracer, or the same with dtracer's ray offsets (define_dtpath)")
    ap.add_argument("--sampler", default="independent", choices=SAMPLERS,
                    help="Mitsuba's sampler; refused if it would round --spp (ldsampler: 4^k, "
                         "orthogonal: p^2, p prime)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time", nargs="+", metavar="SAMPLER:SPP",
                    help="timed renders of these configurations for every --seeds (time_samplers)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2], help="with --time")
    ap.add_argument("--threads", type=int, default=1, help="Dr.Jit threads (1: no worker threads)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    args = ap.parse_args()

    dr, mi, error = import_mitsuba(args.variant)
    if mi is None:
        print(f"mitsuba_peer: skipped: Mitsuba 3 ({args.variant}) cannot be imported: {error}")
        return 0
    dr.set_thread_count(args.threads)
    mi.set_log_level(mi.LogLevel.Warn)
    define_phong(dr, mi)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        if args.time:
            time_samplers(dr, mi, args)
            return 0
        t0 = time.perf_counter()
        scene = mi.load_dict(scene_dict(mi, args.export_dir, args.spp, args.bounces, args.seed,
                                        args.sampler, args.integrator))
        load_s = time.perf_counter() - t0
        used = scene.sensors()[0].sampler().sample_count()
        if used != args.spp:
            raise Unsupported(f"the {args.sampler} sampler takes {used} spp, not {args.spp}")
    except Unsupported as why:
        print(f"mitsuba_peer: refused: {why}; Mitsuba would render a different scene", file=sys.stderr)
        return 3
    acc = None
    wall, cpu = [], []
    for p in range(args.passes):
        img, w, c, _, _ = render_once(dr, mi, scene, scene.sensors()[0], args.spp, args.seed + p)
        wall.append(w)
        cpu.append(c)
        acc = img.astype(np.float64) if acc is None else acc + img
    acc /= args.passes
    if args.output.endswith(".npy"):
        np.save(args.output, acc.astype(np.float32))
    else:
        # Bitmap.write deadlocks without worker threads (Mitsuba 3.9.1): untimed, so give it some.
        dr.set_thread_count(2)
        mi.Bitmap(acc.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(args.output)
        dr.set_thread_count(args.threads)
    print(json.dumps({"renderer": "mitsuba", "version": mi.__version__, "drjit": dr.__version__,
                      "variant": args.variant, "integrator": args.integrator, "sampler": args.sampler,
                      "threads": dr.thread_count(), "spp": args.spp, "passes": args.passes,
                      "load_s": load_s, "render_wall_s": wall, "render_cpu_s": cpu,
                      "output": args.output}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
