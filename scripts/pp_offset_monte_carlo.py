"""Monte Carlo: perspective-centre and IOP error of the DLT against principal-point offset.

The seed's final analysis claims that as xp and yp grow, the three planes whose
intersection is X0 become nearly parallel and the recovery weakens. This script measures
that on the seed's camera (cx 150 mm, cy 140 mm, X0 (1000, 1000, 2000) m, omega = phi =
kappa = 3 deg, the eight object points) with xp = yp = offset, two kinds of noise:

  image noise   N(0, sigma) mm on every image coordinate, then the DLT (``--method``)
                and the closed-form decomposition;
  DLT noise     uniform rounding of every L to 8 decimals (what the slides' printed
                tables did), then the closed-form decomposition.

It writes a PNG (matplotlib) with the RMS error of X0, Y0, Z0 and of xp, cx against the
offset, and prints the numbers.

    python scripts/pp_offset_monte_carlo.py --out pp_offset.png [--sigma-mm 0.005] [--trials 400]
"""

import argparse
import sys

import numpy as np

from dltlab.atomic import write_with
from dltlab.core import Eop, Iop, decompose, dlt_from_orientation, estimate_dlt, ground_to_image
from dltlab.core.slides.experiments import seed_points


def simulate(offsets, sigma_mm, trials, method, seed):
    rng = np.random.default_rng(seed)
    X = seed_points()
    eop = Eop.from_degrees(1000, 1000, 2000, 3, 3, 3)
    rows = []
    for off in offsets:
        iop = Iop(off, off, 150.0, 140.0)
        xy = ground_to_image(X, iop, eop)
        L = dlt_from_orientation(iop, eop)
        img, dlt = [], []
        for _ in range(trials):
            d = decompose(estimate_dlt(X, xy + rng.normal(0, sigma_mm, xy.shape), method=method).L, XYZ=X)
            img.append(np.r_[d.X0 - eop.centre, d.xp - off, d.cx - 150.0])
            d = decompose(L + rng.uniform(-0.5e-8, 0.5e-8, 11), XYZ=X)
            dlt.append(np.r_[d.X0 - eop.centre, d.xp - off, d.cx - 150.0])
        rows.append((off, np.sqrt(np.mean(np.square(img), 0)), np.sqrt(np.mean(np.square(dlt), 0))))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="PNG file to write")
    ap.add_argument("--sigma-mm", type=float, default=0.005)
    ap.add_argument("--trials", type=int, default=400)
    ap.add_argument("--method", default="l12", choices=("l12", "normalized", "hartley"))
    ap.add_argument("--max-offset-mm", type=float, default=40.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if not a.out.lower().endswith(".png"):
        print(f"pp_offset_monte_carlo: --out must name a .png file; got {a.out!r}", file=sys.stderr)
        return 2
    if a.trials < 10 or a.sigma_mm <= 0:
        print("pp_offset_monte_carlo: --trials must be >= 10 and --sigma-mm > 0", file=sys.stderr)
        return 2
    offsets = np.linspace(0, a.max_offset_mm, 9)
    rows = simulate(offsets, a.sigma_mm, a.trials, a.method, a.seed)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["X0 (m)", "Y0 (m)", "Z0 (m)", "xp (mm)", "cx (mm)"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, k, title in ((axes[0], 1, f"image noise sigma = {a.sigma_mm} mm, DLT '{a.method}'"),
                         (axes[1], 2, "DLT parameters rounded to 8 decimals (as the slides)")):
        for j, n in enumerate(names):
            ax.plot(offsets, [r[k][j] for r in rows], marker="o", label=n)
        ax.set_xlabel("principal-point offset xp = yp (mm)")
        ax.set_ylabel("RMS error")
        ax.set_yscale("log")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Seed camera, 8 object points, {a.trials} trials per offset")
    fig.tight_layout()
    write_with(a.out, lambda tmp: fig.savefig(tmp, dpi=110))

    print(f"{'offset_mm':>9} | image noise: " + " ".join(f"{n:>9}" for n in names)
          + " | DLT rounding: " + " ".join(f"{n:>9}" for n in names))
    for off, img, dl in rows:
        print(f"{off:9.1f} |              " + " ".join(f"{v:9.4f}" for v in img)
              + " |               " + " ".join(f"{v:9.2e}" for v in dl))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
