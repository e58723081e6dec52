"""ChArUco corners against the true projection: OpenCV's own, OpenCV's cornerSubPix on
them, and dltlab's pattern alignment (``detect.charuco``), side by side, at 16 and 64
Cycles samples, on the shipped two-board scene and on random board poses.

For each it prints the RMS and the median of |detected - true| and the mean residual
vector (the bias), in px. OpenCV 4.11's CharucoDetector returns its corners about half a
pixel off in both axes (its pixel-centre convention differs from the render's, with the
first pixel's centre at 0); the bias column shows it.

Then, on the same renders, dltlab's alignment at other ECC settings (iterations, template
resolution as a fraction of the board raster): the RMS and the detection seconds of each,
beside the shipped ``detect.charuco.ECC_ITERATIONS`` and ``TEMPLATE_FACTOR``. A run with
the default arguments writes the pooled RMS and bias table into
docs/benchmarks/detection.md (``_docs.write_table``).

    python benchmarks/charuco_accuracy.py [--samples 16 64] [--random 2]
"""

import argparse
import copy
import json
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from dltlab import scene_file
from dltlab.core.frames import project_to_pixels
from dltlab.detect import charuco, read_image
from dltlab.detect.charuco import detect_charuco

ROOT = Path(__file__).resolve().parents[1]
ECC_SETTINGS = [(40, 1), (12, 1), (12, 2), (20, 2), (12, 3)]   # (iterations, template factor)


def stats(e):
    n = np.linalg.norm(e, axis=1)
    return f"rms {np.sqrt((n ** 2).mean()):.4f}  median {np.median(n):.4f}  max {n.max():.4f}  " \
           f"bias ({e[:, 0].mean():+.4f}, {e[:, 1].mean():+.4f})"


def measure(sc, png):
    img = read_image(png)
    truth = dict(zip(sc.ids, project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px,
                                                sc.pitch_mm).uv))
    det = detect_charuco(img, sc.boards, sc.dictionary, sc.ids)
    raw_ids = list(det.raw_uv)
    raw = np.array([det.raw_uv[i] for i in raw_ids], np.float32).reshape(-1, 1, 2)
    sub = cv2.cornerSubPix(np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8), raw.copy(), (3, 3), (-1, -1),
                           (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-4)).reshape(-1, 2)
    return {"opencv": np.array([det.raw_uv[i] - truth[i] for i in raw_ids]),
            "opencv+cornerSubPix": np.array([s - truth[i] for i, s in zip(raw_ids, sub)]),
            "dltlab (pattern alignment)": np.array([u - truth[i] for i, u in zip(det.ids, det.uv)]),
            }, len(sc.ids), len(det.ids), len(det.excluded)


def random_poses(data, rng):
    d = copy.deepcopy(data)
    for b in d["targets"]["boards"]:
        b["pose"]["phi_deg"] += float(rng.uniform(-10, 10))
        b["pose"]["kappa_deg"] += float(rng.uniform(-20, 20))
        b["pose"]["omega_deg"] += float(rng.uniform(-10, 10))
    return d


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[16, 64])
    ap.add_argument("--random", type=int, default=2, help="random board poses besides the shipped scene")
    a = ap.parse_args(argv)
    from dltlab.blender import build, render

    base = json.loads((ROOT / "scenes" / "charuco-pair.json").read_text())
    rng = np.random.default_rng(0)
    scenes = [("charuco-pair", base)] + [(f"random-{k}", random_poses(base, rng)) for k in range(a.random)]
    renders = []
    all_scenes = {}          # (samples, method): the pooled errors, for the docs table
    with tempfile.TemporaryDirectory() as tmp:
        for samples in a.samples:
            pooled = {}
            for name, data in scenes:
                data = dict(data, render={**data["render"], "samples": samples})
                sc = scene_file.validate(data, name)
                bscene, _ = build.fresh_scene(sc)
                png = Path(tmp) / f"{name}-{samples}.png"
                render.render_still(bscene, png)
                renders.append((samples, sc, read_image(png)))
                res, declared, used, excluded = measure(sc, png)
                print(f"{name:<14} {samples:3d} samples: {used} of {declared} corners used, {excluded} excluded")
                for method, e in res.items():
                    print(f"    {method:<28} {stats(e)}")
                    pooled.setdefault(method, []).append(e)
            for method, es in pooled.items():
                print(f"all scenes     {samples:3d} samples  {method:<28} {stats(np.concatenate(es))}")
                all_scenes[samples, method] = np.concatenate(es)
    ecc_settings(renders)
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a):
        write_table("benchmarks/detection", "charuco-accuracy", docs_table(all_scenes, a.samples))
    return 0


def docs_table(errors, samples):
    """Every method's RMS and bias over all scenes per sample count, as
    docs/benchmarks/detection.md shows them ("ChArUco corners")."""
    from _docs import markdown_table

    labels = {"opencv": f"OpenCV {'.'.join(cv2.__version__.split('.')[:2])} `CharucoDetector`",
              "opencv+cornerSubPix": "OpenCV's, then `cornerSubPix` (3×3)",
              "dltlab (pattern alignment)": "dltlab (pattern alignment)"}
    rows = []
    for method, label in labels.items():
        row = [label]
        for s in samples:
            e = errors[s, method]
            rms = np.sqrt((np.linalg.norm(e, axis=1) ** 2).mean())
            row += [f"{rms:.4f}", f"({e[:, 0].mean():+.3f}, {e[:, 1].mean():+.3f})".replace("-", "−")]
        rows.append(row)
    return markdown_table(["corners"] + [h for s in samples for h in (f"{s} samples RMS", "bias")], rows)


def ecc_settings(renders):
    shipped = (charuco.ECC_ITERATIONS, charuco.TEMPLATE_FACTOR)
    print(f"\ndltlab's alignment at other ECC settings (all scenes; shipped: {shipped[0]} iterations, "
          f"template factor {shipped[1]}):")
    try:
        for it, factor in ECC_SETTINGS:
            charuco.ECC_ITERATIONS, charuco.TEMPLATE_FACTOR = it, factor
            for samples in sorted({r[0] for r in renders}):
                errs, seconds = [], 0.0
                for s, sc, img in renders:
                    if s != samples:
                        continue
                    truth = dict(zip(sc.ids, project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px,
                                                                sc.height_px, sc.pitch_mm).uv))
                    t = time.perf_counter()
                    det = detect_charuco(img, sc.boards, sc.dictionary, sc.ids)
                    seconds += time.perf_counter() - t
                    errs.append(np.array([u - truth[i] for i, u in zip(det.ids, det.uv)]))
                mark = "  (shipped)" if (it, factor) == shipped else ""
                print(f"  {it:2d} iterations, factor {factor}, {samples:3d} samples: {stats(np.concatenate(errs))}  "
                      f"detection {seconds:.2f} s{mark}")
    finally:
        charuco.ECC_ITERATIONS, charuco.TEMPLATE_FACTOR = shipped


if __name__ == "__main__":
    sys.exit(main())
