"""ArUco markers in a crowd: centre errors against the true projection as the gap closes.

One field per spacing: 14 x 9 markers (36 px across in the image) on a grid in the image,
back-projected onto three depth levels 1 m apart, 30 m from a 1920 x 1280 camera (cx != cy,
offset principal point) looking 20 degrees oblique, rendered with Cycles (16 samples) and
detected as ``dltlab check`` does (``check.observe.detect_targets``). The spacing is the
distance between neighbouring marker centres in marker sides: at 1.3 the quiet zones (one
cell each side) touch, at 2.2 a neighbour lies outside the alignment window.

Per spacing it prints matched / excluded, and the RMS, median, 90th percentile, largest
and mean error vector of the centres (px); a run with the default arguments writes that
table into docs/benchmarks/detection.md (``_docs.write_table``). About 60 s on 2 cores.

    python benchmarks/aruco_crowd.py [--spacings 1.3 1.6 2.2] [--samples 16]
"""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from dltlab import fields, scene_file
from dltlab.core import Eop, Iop
from dltlab.core.frames import project_to_pixels

W, H, PITCH = 1920, 1280, 0.005
SIDE_PX = 36.0
COLS, ROWS = 14, 9
DIST, TILT_DEG = 30.0, 20.0


def field(spacing, samples):
    c = 0.5 * W * PITCH / np.tan(np.radians(25))
    iop = Iop(0.05, -0.03, c, c * 1.004, 0.0)
    t = np.radians(TILT_DEG)
    eop = Eop.from_degrees(0.0, -DIST * np.sin(t), DIST * np.cos(t), TILT_DEG, 2.0, 10.0)
    rng = np.random.default_rng(1)
    step = (spacing * SIDE_PX, spacing * SIDE_PX)
    uv = fields.grid_px(COLS, ROWS, (W / 2 - (COLS - 1) / 2 * step[0], H / 2 - (ROWS - 1) / 2 * step[1]), step,
                        (0, 0), rng)
    levels = np.array([0.0, 1.0, 2.0])[rng.integers(3, size=len(uv))]
    X = fields.back_project(uv, levels, iop, eop, W, H, PITCH)
    return {"name": f"crowd-{spacing:g}",
            "camera": {"xp_mm": iop.xp, "yp_mm": iop.yp, "cx_mm": iop.cx, "cy_mm": iop.cy, "alpha_rad": 0.0,
                       "X0": eop.X0, "Y0": eop.Y0, "Z0": eop.Z0, "omega_deg": TILT_DEG, "phi_deg": 2.0,
                       "kappa_deg": 10.0, "width_px": W, "height_px": H, "pixel_pitch_mm": PITCH},
            "targets": {"kind": "aruco", "size": SIDE_PX * DIST / (c / PITCH), "normal": [0, 0, 1],
                        "dictionary": "DICT_4X4_250", "points": fields.points_json(X, first_id=0)},
            "render": {"engine": "CYCLES", "samples": samples, "seed": 0}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spacings", type=float, nargs="+", default=[1.3, 1.6, 2.2])
    ap.add_argument("--samples", type=int, default=16)
    a = ap.parse_args(argv)
    if a.samples < 1 or min(a.spacings) <= 1.0:
        print("aruco_crowd: --samples must be >= 1 and every spacing > 1 side", file=sys.stderr)
        return 2
    from dltlab.blender import build, render
    from dltlab.check.observe import detect_targets
    from dltlab.detect import read_image

    print(f"{'spacing':>7} {'markers':>7} {'matched':>7} {'excluded':>8} {'rms':>7} {'median':>7} {'p90':>7} "
          f"{'max':>7}  mean (u, v) px")
    table = []               # the docs table's rows: the lines printed
    with tempfile.TemporaryDirectory() as tmp:
        for sp in a.spacings:
            data = field(sp, a.samples)
            sc = scene_file.validate(data, data["name"])
            bscene, _ = build.fresh_scene(sc)
            png = Path(tmp) / f"{sp:g}.png"
            render.render_still(bscene, png)
            det, _ = detect_targets(sc, read_image(png))
            truth = project_to_pixels(sc.points, sc.iop, sc.eop, W, H, PITCH).uv
            index = {pid: k for k, pid in enumerate(sc.ids)}
            e = np.array([u - truth[index[i]] for i, u in zip(det.ids, det.uv)]).reshape(-1, 2)
            n = np.linalg.norm(e, axis=1)
            print(f"{sp:7.2f} {len(sc.ids):7d} {len(det.ids):7d} {len(det.excluded):8d} "
                  f"{np.sqrt(np.mean(n ** 2)):7.4f} {np.median(n):7.4f} {np.percentile(n, 90):7.4f} {n.max():7.4f}"
                  f"  ({e[:, 0].mean():+.4f}, {e[:, 1].mean():+.4f})", flush=True)
            table.append([f"{sp:g}", len(det.ids), len(det.excluded), *(f"{x:.4f}" for x in (
                np.sqrt(np.mean(n ** 2)), np.median(n), np.percentile(n, 90), n.max()))])
    from _docs import documented_run, markdown_table, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a):
        write_table("benchmarks/detection", "aruco-crowd", markdown_table(
            ["spacing (sides)", f"matched / {COLS * ROWS}", "excluded", "RMS px", "median", "90th pct", "max"],
            table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
