#!/usr/bin/env python3
"""MSE of images against a reference given as two independent halves.

    python3 bench/peer/image_mse.py REF_A.exr REF_B.exr IMAGE.exr|IMAGE.npy [...]

MSE is eq. 6.1 squared (mean over pixels of |dRGB|^2, linear radiance)
against (A + B) / 2, minus that reference's own variance, mean |A - B|^2 / 4
(the reference's noise adds to every MSE). Also prints which share of the
MSE the worst 0.1 % and 1 % of pixels carry. Reads EXR through Mitsuba's
Bitmap (bench/peer/install-peer.sh; exits 0 with a message without it) and
the .npy images of `mitsuba_peer.py --time`.
"""
import sys

import numpy as np


def main():
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    try:
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
    except Exception as e:  # noqa: BLE001
        print(f"image_mse: skipped: Mitsuba 3 cannot be imported ({e}); run bench/peer/install-peer.sh")
        return 0
    def load(path):
        image = np.load(path) if path.endswith(".npy") else np.array(mi.Bitmap(path))
        return image.astype(np.float64)[..., :3]

    a, b = load(sys.argv[1]), load(sys.argv[2])
    ref, ref_var = (a + b) / 2, float(np.mean(np.sum((a - b) ** 2, axis=-1)) / 4)
    print(f"reference variance {ref_var:.3e}")
    for path in sys.argv[3:]:
        e = np.sum((load(path) - ref) ** 2, axis=-1)
        worst = np.sort(e.ravel())[::-1]
        top = lambda f: worst[: max(1, int(len(worst) * f))].sum() / e.sum()  # noqa: E731
        print(f"{path}: MSE {e.mean() - ref_var:.4e}  (worst 0.1 % of pixels: {top(0.001):.0%},"
              f" worst 1 %: {top(0.01):.0%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
