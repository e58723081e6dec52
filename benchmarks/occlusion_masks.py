"""ArUco markers that hide each other, without Blender: the check's detection with and
without the camera's footprints, and what masking costs a small marker.

The fields are the tests' synthetic ones (``tests/detect/occluded_synthetic.py``): markers
on a grid laid out on the ground, on 3-5 heights, seen 0-60 degrees oblique, drawn by the
painter's algorithm (a nearer marker covers a farther one), supersampled 4 times and
blurred by 0.5 px; a third of them with the approximation at the full tolerance. Every
field goes through ``check.observe.detect_targets`` three ways:

* ``footprints``: as the check runs it;
* ``any size``: the same with MIN_MASKED_CELL_PX at 0 (a masked marker is used however
  small its cells), the table by cell size that chose the limit;
* ``corners only``: the predictions stripped of their footprints, so that the neighbours
  are judged from the detected corners alone, as before the footprints (the baseline).

For each: markers used, wrong matches (> 1 px from their own projection), markers used
although a nearer one's image overlaps theirs by more than 0.5 px^2 (from the true
outlines rasterised at 1/8 px), and the used markers' error against the truth (RMS,
median, 90th percentile, max). Then, for ``any size``, the error of the used markers by
the width of their cells at their narrowest, masked and not. A run with the default
arguments writes the table of the three ways into docs/benchmarks/detection.md
(``_docs.write_table``).

    python benchmarks/occlusion_masks.py [--fields 40] [--seed 0]
"""

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "detect"))      # the tests' synthetic renderer

from occluded_synthetic import random_occluded_scene, render_scene  # noqa: E402
from test_occlusion_fields import _errors, _truth, _used_behind_another  # noqa: E402

from dltlab import scene_file  # noqa: E402
from dltlab.check import observe  # noqa: E402
from dltlab.detect import aruco  # noqa: E402

CELL_BINS = [(0, 1.5), (1.5, 2), (2, 2.5), (2.5, 3), (3, 4), (4, 6), (6, np.inf)]


class CornersOnly(observe.CameraModel):
    """The check's camera model with its predictions' footprints removed."""

    def predict(self, ids, uv):
        p = super().predict(ids, uv)
        return None if p is None else dataclasses.replace(p, footprints=None)


def run(fields, way):
    """Per field (sc, det, {id: (masked, narrowest cell px)})."""
    out = []
    saved = aruco.MIN_MASKED_CELL_PX
    if way == "any size":
        aruco.MIN_MASKED_CELL_PX = 0.0
    orig = aruco.occlusion_plans
    try:
        for sc, img in fields:
            info = {}

            def spy(pred, ids, cells, shape, info=info):
                plans = orig(pred, ids, cells, shape)
                for k, i in enumerate(ids):
                    info[int(i)] = (bool(plans[int(i)].zones), float(2 * pred.minor_px[k] / cells))
                return plans
            aruco.occlusion_plans = spy
            model = CornersOnly(sc) if way == "corners only" else observe.CameraModel(sc)
            det = aruco.detect_aruco(img, sc.dictionary, sc.ids, model)
            out.append((sc, det, info))
    finally:
        aruco.MIN_MASKED_CELL_PX = saved
        aruco.occlusion_plans = orig
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fields", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if a.fields < 1:
        print("occlusion_masks: --fields must be >= 1", file=sys.stderr)
        return 2
    t = time.perf_counter()
    fields = []
    for f in range(a.fields):
        data = random_occluded_scene(np.random.default_rng(a.seed + f), "aruco")
        sc = scene_file.validate(data, f"aruco field {a.seed + f}")
        fields.append((sc, render_scene(sc)))
    print(f"{a.fields} fields, {sum(len(sc.ids) for sc, _ in fields)} markers, drawn in "
          f"{time.perf_counter() - t:.1f} s")
    print(f"{'way':<14} {'used':>5} {'wrong':>5} {'hidden_used':>11} {'rms_px':>7} {'median':>7} {'p90':>7} "
          f"{'max':>7} {'s':>6}")
    results = {}
    table = []               # the docs table's rows: the lines just printed
    for way in ("footprints", "any size", "corners only"):
        t = time.perf_counter()
        res = run(fields, way)
        dt = time.perf_counter() - t
        err = np.concatenate([_errors(sc, det, _truth(sc)) for sc, det, _ in res])
        wrong = int((err > 1.0).sum())
        good = err[err <= 1.0]
        hidden_used = sum(len(_used_behind_another(sc, det)) for sc, det, _ in res)
        results[way] = (res, good)
        print(f"{way:<14} {len(err):5d} {wrong:5d} {hidden_used:11d} {np.sqrt(np.mean(good ** 2)):7.4f} "
              f"{np.median(good):7.4f} {np.percentile(good, 90):7.4f} {good.max():7.4f} {dt:6.1f}")
        table.append([way, len(err), wrong, hidden_used, *(f"{x:.4f}" for x in (
            np.sqrt(np.mean(good ** 2)), np.median(good), np.percentile(good, 90), good.max()))])
    print("\nany size: used markers' error (px) by their cells' width at the narrowest")
    print(f"{'masked':<7} {'cell px':<10} {'n':>5} {'median':>7} {'p90':>7} {'max':>7} {'> 0.1':>6}")
    rows = []
    for sc, det, info in results["any size"][0]:
        for i, e in zip(det.ids, _errors(sc, det, _truth(sc))):
            if int(i) in info and e <= 1.0:
                rows.append((*info[int(i)], e))
    R = np.array(rows)
    for masked in (False, True):
        for lo, hi in CELL_BINS:
            s = (R[:, 0] == masked) & (R[:, 1] >= lo) & (R[:, 1] < hi)
            if s.any():
                e = R[s, 2]
                print(f"{'yes' if masked else 'no':<7} {f'{lo:g}-{hi:g}':<10} {int(s.sum()):5d} {np.median(e):7.4f} "
                      f"{np.percentile(e, 90):7.4f} {e.max():7.4f} {int((e > 0.1).sum()):6d}")
    fp, base = results["footprints"][1], results["corners only"][1]
    print(f"\nrms_px footprints={np.sqrt(np.mean(fp ** 2)):.4f} corners_only={np.sqrt(np.mean(base ** 2)):.4f}")
    from _docs import documented_run, markdown_table, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a):
        write_table("benchmarks/detection", "occlusion-masks", markdown_table(
            ["way", "used", "wrong", "hidden_used", "RMS px", "median", "90th pct", "max"], table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
