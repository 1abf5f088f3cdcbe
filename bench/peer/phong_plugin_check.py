#!/usr/bin/env python3
"""Checks the dtphong Mitsuba plugin of mitsuba_peer.py on its own: for n = 10, 100, 1000,
several incidence angles and both sides, the mean sample weight is the albedo (0.9 at
normal incidence), sample weights equal eval/pdf, pdf() equals the sampled pdf, and eval
and pdf integrated over the sphere by uniform sampling agree. python3 bench/peer/phong_plugin_check.py"""
import sys; import os; sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba_peer as mp, numpy as np
dr, mi, e = mp.import_mitsuba('llvm_ad_rgb')
if mi is None:
    print(f'phong_plugin_check: skipped: Mitsuba 3 cannot be imported: {e}')
    sys.exit(0)
dr.set_thread_count(1)
mp.define_phong(dr, mi)
N = 1 << 20
for n in (10, 100, 1000):
    b = mi.load_dict({"type": "dtphong", "kd": {"type": "rgb", "value": [.2, .2, .2]}, "ks_r": .7, "ks_g": .7, "ks_b": .7, "exponent": float(n)})
    for theta in (0.0, 0.6, 1.3):
        for side in (1, -1):
            si = dr.zeros(mi.SurfaceInteraction3f, N)
            si.wi = mi.Vector3f(float(np.sin(theta)), 0.0, float(side*np.cos(theta)))
            si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
            ctx = mi.BSDFContext()
            rng = np.random.default_rng(1)
            s1 = mi.Float(rng.random(N)); s2 = mi.Point2f(rng.random(N), rng.random(N))
            bs, w = b.sample(ctx, si, s1, s2)
            albedo_sample = np.array(w)[0].mean()
            # consistency: w == eval/pdf for sampled directions
            ev, pdf = b.eval_pdf(ctx, si, bs.wo)
            ev, pdf, wv, bp = np.array(ev)[0], np.array(pdf), np.array(w)[0], np.array(bs.pdf)
            ok = bp > 0
            cons = np.max(np.abs(wv[ok] - ev[ok]/pdf[ok]) / np.maximum(wv[ok], 1e-6))
            pdf_err = np.max(np.abs(bp[ok]-pdf[ok])/pdf[ok])
            # uniform-sphere integral of eval (f cos) -> albedo, and of pdf -> mass in the hemisphere
            u = mi.warp.square_to_uniform_sphere(mi.Point2f(rng.random(N), rng.random(N)))
            ev2, pdf2 = b.eval_pdf(ctx, si, u)
            albedo_uniform = np.array(ev2)[0].mean() * 4 * np.pi
            mass = np.array(pdf2).mean() * 4 * np.pi
            # analytic diffuse part 0.2 + glossy: 0.7 * (n+2)/(2pi) * int cos^n a cos t
            print(f"n={n:5d} theta={theta} side={side:+d}: albedo by sampling {albedo_sample:.4f}, by uniform {albedo_uniform:.4f}, pdf mass {mass:.4f}, w vs eval/pdf max rel {cons:.2e}, pdf max rel {pdf_err:.2e}, wo side ok {np.all(np.sign(np.array(bs.wo)[2][ok])==side)}")
