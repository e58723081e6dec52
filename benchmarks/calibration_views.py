"""Calibration-grade views: ``dltlab dataset --poses calibration`` against today's random
poses, each calibrated by OpenCV from dltlab's corners and graded by ``dltlab score
--calibration``.

The camera and board: ``benchmarks/calibration_truth.py``'s scene (``scene_dict``) at
800 x 600 px (fx 833.3, fy 835.8 px; one ChArUco board of 12 x 9 squares of 30 mm,
DICT_4X4_250, 88 inner corners, on the ground), the declared camera 0.9 m above the
board's centre looking straight down, default render settings. Two lenses: **ideal**
(no distortion) and **distorted** (k1 -0.2, k2 0.05, p1 0.001, p2 -0.0008, k3 0: the
scene's own, rendered through Blender's OSL camera).

Two pose kinds, each one ``dltlab dataset`` run of 40 views, seed 0, 2 workers:

* **random**: ``--poses random`` with its defaults, as a user gets them today: the
  declared centre plus up to 20 % of its distance per axis, looking at the board's centre
  jittered by 5 % of its extent, rolled within +-10 degrees;
* **planned**: ``--poses calibration`` with its defaults (8 x 6 cells, tilts up to 45
  degrees).

Both planners give the first k views of an n-view dataset to the k-view one (random:
each pose depends on (seed, view) alone; calibration: the greedy plan in order,
``dataset.calibration_poses``; the benchmark checks both on the planner's EOPs). So the 10-
and 20-view datasets are made from the 40-view one by the tool's own resume: their
folders get the first views' files and the dataset.json ``dataset.config.settings`` writes
for that view count, and ``dltlab dataset --resume`` finds every view present, renders
none, and writes their coverage, exports and manifest; ``dltlab dataset verify`` then
passes on each (checked).

For each of the 12 datasets: dltlab's own corners (``views/NNNNNN.det.json``) of every
view with at least 6 go to ``cv2.calibrateCameraExtended`` (k1 k2 p1 p2 k3 free, default
flags and criteria), written as an OpenCV YAML with its ``stdDeviationsIntrinsics``, and
``dltlab score DIR --calibration YML --json`` grades it: its projection error over the
whole frame and over the covered region (the hull of the dataset's true projections),
as given and after the aligning rotation, and each parameter's |error| / sigma. The
coverage: dataset.json's (true projections, ``dataset.coverage``) and the same cells
counted from the detected corners. For the distorted lens, a second pass too, as a user
without the truth runs it (``benchmarks/calibration_truth.py``): every view's corners
found again with the first calibration's lens (``detect_charuco(..., undistort=(K,
dist))``: refined in undistorted pixels), and calibrated again. For the ideal lens, the
same corners calibrated with p1 = p2 = 0 held (``CALIB_ZERO_TANGENT_DIST``, the true
lens's model), to show what the principal point's error trades with.

Three tables (``calibration_views``, the per-parameter ``calibration_views_sigma`` and
``calibration_views_tangential``) go to docs/benchmarks/calibration.md, and the 20-view
coverage maps of the ideal camera to docs/images/coverage_random.png and
coverage_planned.png, when the run has the default arguments. Last line: ``KEY=value``
(the 20-view rows; the distorted lens's after two passes).

    python benchmarks/calibration_views.py [--quick] [--workers 2]

``--quick``: 8 views of 400 x 300 px, the 4 and 8 view rows, no docs.
"""

import argparse
import importlib.util
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from dltlab import scene_file
from dltlab.core.distortion import Distortion
from dltlab.dataset import calibration_poses, config, coverage
from dltlab.detect import read_image
from dltlab.detect.charuco import detect_charuco
from dltlab.formats.opencv import write_opencv_file

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import documented_run, write_table  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build" / "bench" / "calibration_views"
DLTLAB = Path(sys.executable).with_name("dltlab")
IMAGES = ROOT / "docs" / "images"
HEIGHT_M = 0.9                 # the declared camera above the board's centre
COUNTS = (10, 20, 40)
QUICK = {"counts": (4, 8), "width": 400, "height": 300}
LENSES = {"ideal": {}, "distorted": None}     # None: calibration_truth's DIST
PASSES = {"ideal": (1,), "distorted": (1, 2)}  # a second pass refines the corners in a lens
PARAMS = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
MIN_CORNERS = 6


def scene_dict(width, height, lens):
    spec = importlib.util.spec_from_file_location("calibration_truth", ROOT / "benchmarks" / "calibration_truth.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    d = mod.scene_dict(width, height, dist=LENSES[lens])
    if not d["camera"]["distortion"]:
        del d["camera"]["distortion"]
    d["name"] = f"calibration-views-{lens}"
    d["camera"]["Z0"] = HEIGHT_M
    return d


def _run(args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True)


def dataset(scene_path, kind, views, workers):
    """(folder, seconds or None where a complete, verified copy was reused)."""
    out = BUILD / f"{scene_path.stem}-{kind}-{views}"
    _, cfg = config.settings(scene_path, views, kind, 0, 6, {})
    if (out / "manifest.json").is_file():
        old = json.loads((out / "dataset.json").read_text())
        old.pop("coverage", None)
        if old == cfg and _run([DLTLAB, "dataset", "verify", out]).returncode == 0 and _as_planned(out, scene_path,
                                                                                                  kind, views):
            return out, None
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    cmd = [DLTLAB, "dataset", "--scene", scene_path, "--views", views, "--out", out, "--poses", kind,
           "--workers", workers]
    print("rendering: " + " ".join(str(c) for c in cmd), flush=True)
    r = _run(cmd)
    if r.returncode != 0:
        sys.exit(f"dltlab dataset failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    return out, time.perf_counter() - t0


def _as_planned(out, scene_path, kind, views):
    """The rendered views are at the poses the planner gives now (a dataset rendered by an
    older planner is rendered again)."""
    sc, cfg = config.settings(scene_path, views, kind, 0, 6, {})
    for v in range(views):
        e = config.plan(sc, cfg, v)[0]
        t = json.loads((out / "views" / f"{v:06d}.json").read_text())["eop"]
        if max(abs(t[k] - getattr(e, k)) for k in ("X0", "Y0", "Z0")) > 1e-5:
            return False
    return True


def prefix(full, scene_path, kind, views):
    """The ``views``-view dataset from the first views of ``full`` (module docstring)."""
    out = BUILD / f"{scene_path.stem}-{kind}-{views}"
    shutil.rmtree(out, ignore_errors=True)
    (out / "views").mkdir(parents=True)
    for v in range(views):
        for p in (full / "views").glob(f"{v:06d}.*"):
            shutil.copy2(p, out / "views" / p.name)
    _, cfg = config.settings(scene_path, views, kind, 0, 6, {})
    (out / "dataset.json").write_text(json.dumps(cfg, indent=1, sort_keys=True))
    r = _run([DLTLAB, "dataset", "--scene", scene_path, "--views", views, "--out", out, "--poses", kind, "--resume"])
    if r.returncode != 0 or "0 rendered now" not in r.stdout:
        sys.exit(f"the {views}-view prefix of {full.name} did not finish without rendering:\n"
                 f"{r.stdout}{r.stderr[-2000:]}")
    v = _run([DLTLAB, "dataset", "verify", out])
    if v.returncode != 0:
        sys.exit(f"dltlab dataset verify failed on {out}:\n{v.stdout[-2000:]}")
    return out


def check_prefix_plans(scene_path, kind, counts):
    """Every shorter plan is the start of the longest (the planners' promise)."""
    sc, cfg_n = config.settings(scene_path, counts[-1], kind, 0, 6, {})
    longest = [config.plan(sc, cfg_n, v)[0] for v in range(counts[-1])]
    for n in counts[:-1]:
        _, cfg = config.settings(scene_path, n, kind, 0, 6, {})
        if [config.plan(sc, cfg, v)[0] for v in range(n)] != longest[:n]:
            sys.exit(f"{kind}: the {n}-view plan is not the start of the {counts[-1]}-view plan")


def read_views(folder):
    truth, dets = [], []
    for p in sorted((folder / "views").glob("[0-9]*.json")):
        if p.name.endswith(".det.json"):
            continue
        t = json.loads(p.read_text())
        d = json.loads(p.with_suffix("").with_suffix(".det.json").read_text())["detections"]
        truth.append(t)
        dets.append((np.array([g["id"] for g in d], int),
                     np.array([[g["u"], g["v"]] for g in d], float).reshape(-1, 2)))
    return truth, dets


def calibrate(truth, dets, size, flags=0):
    pts = {g["id"]: (g["X"], g["Y"], g["Z"]) for g in truth[0]["targets"]}
    obj, img = [], []
    for ids, uv in dets:
        if len(ids) >= MIN_CORNERS:
            obj.append(np.array([pts[int(i)] for i in ids], np.float32).reshape(-1, 1, 3))
            img.append(uv.astype(np.float32).reshape(-1, 1, 2))
    rms, K, d, _, _, std_i, _, _ = cv2.calibrateCameraExtended(obj, img, size, None, None, flags=flags)
    return rms, K, d.ravel()[:5], std_i, len(obj), sum(len(o) for o in obj)


def second_pass(folder, truth, K, d):
    """dltlab's corners found again, each refined in undistorted pixels through the lens
    (K, d) of the first calibration (a user's second pass: no truth used)."""
    sc = scene_file.validate(json.loads((folder / "dataset.json").read_text())["scene"], "dataset scene")
    out = []
    for t in truth:
        det = detect_charuco(read_image(folder / "views" / t["image"]), sc.boards, sc.dictionary, sc.ids,
                             undistort=(K, d))
        out.append((np.array(det.ids, int), np.asarray(det.uv, float).reshape(-1, 2)))
    return out


def evaluate(folder, size, passes=1, tangential=True):
    """The dataset's calibration graded, and, where the true lens has no tangential
    distortion (``tangential`` False), the same corners calibrated without it
    (``"no_tangential"``: p1 = p2 = 0, CALIB_ZERO_TANGENT_DIST)."""
    truth, dets = read_views(folder)
    rms, K, d, std_i, used, corners = calibrate(truth, dets, size)
    if passes == 2:
        dets = second_pass(folder, truth, K, d)
        rms, K, d, std_i, used, corners = calibrate(truth, dets, size)
    out = grade(folder, size, passes, "5coef", rms, K, d, std_i)
    out.update(views_used=used, corners=corners)
    if not tangential:
        rms0, K0, d0, std0, _, _ = calibrate(truth, dets, size, cv2.CALIB_ZERO_TANGENT_DIST)
        out["no_tangential"] = grade(folder, size, passes, "radial", rms0, K0, d0, std0)
    det_counts = calibration_poses.cell_counts([uv for _, uv in dets], size[0], size[1],
                                               tuple(out["coverage"]["cells"]))
    out["detected"] = coverage.summary(det_counts)
    return out


def grade(folder, size, passes, model, rms, K, d, std_i):
    yml = folder.with_name(folder.name + f"-{passes}pass-{model}.yml")
    write_opencv_file(yml, K, size[0], size[1], Distortion.from_opencv(d), extra=[("stdDeviationsIntrinsics", std_i)])
    r = _run([DLTLAB, "score", folder, "--calibration", yml, "--json"])
    if r.returncode not in (0, 1):
        sys.exit(f"dltlab score failed (exit {r.returncode}) on {folder.name}:\n{r.stderr[-2000:]}")
    cal = json.loads(r.stdout)["calibration"]
    cov = json.loads((folder / "dataset.json").read_text())["coverage"]
    return {"rms": rms, "coverage": cov, "projection": cal["projection"], "parameters": cal["parameters"]}


def _px(x):
    """A projection error: dltlab score gives none (null) where the calibrated lens folds
    inside the frame, leaving part of it unimaged: the error there is unbounded."""
    return "∞ (lens folds)" if x is None else f"{x:.4f}"


def table(results):
    head = ("| lens | poses | views | passes | cells observed (true / detected) | min / median per cell | corners | "
            "OpenCV RMS px | frame max px | frame RMS px | covered max px | aligned: frame max px | "
            "aligned: frame RMS px |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for (lens, kind, n, passes), r in results.items():
        p, a = r["projection"], r["projection"]["aligned"]
        lines.append(f"| {lens} | {kind} | {n} | {passes} | {100 * r['coverage']['share']:.0f} % / "
                     f"{100 * r['detected']['share']:.0f} % | {r['coverage']['min_per_cell']} / "
                     f"{r['coverage']['median_per_cell']:g} | {r['corners']} | {r['rms']:.4f} | "
                     f"{_px(p['max_frame_px'])} | {_px(p['rms_frame_px'])} | {_px(p['max_covered_px'])} | "
                     f"{_px(a['max_frame_px'])} | {_px(a['rms_frame_px'])} |")
    return "\n".join(lines)


def sigma_table(results):
    lines = ["| lens | poses | views | passes | " + " | ".join(PARAMS) + " |",
             "|---|---|---|---|" + "---|" * len(PARAMS)]
    for (lens, kind, n, passes), r in results.items():
        cells = []
        for k in PARAMS:
            q = r["parameters"][k]["error_over_sigma"]
            cells.append("-" if q is None else f"{q:.1f}")
        lines.append(f"| {lens} | {kind} | {n} | {passes} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def tangential_table(results, counts):
    lines = ["| lens | poses | views | passes | cx error px, 5 coefficients (σ) | cx error px, p1 = p2 = 0 (σ) | "
             "frame max px, 5 coefficients | frame max px, p1 = p2 = 0 | aligned: frame max px, p1 = p2 = 0 |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (lens, kind, n, passes), r in results.items():
        if n == counts[0] or "no_tangential" not in r:
            continue
        z = r["no_tangential"]

        def cx(q):
            p = q["parameters"]["cx"]
            return f"{p['error']:+.4f} ({p['error_over_sigma']:.1f})"
        lines.append(f"| {lens} | {kind} | {n} | {passes} | {cx(r)} | {cx(z)} | "
                     f"{_px(r['projection']['max_frame_px'])} | {_px(z['projection']['max_frame_px'])} | "
                     f"{_px(z['projection']['aligned']['max_frame_px'])} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="8 views of 400 x 300 px; no docs")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    counts = QUICK["counts"] if a.quick else COUNTS
    w, h = (QUICK["width"], QUICK["height"]) if a.quick else (800, 600)
    BUILD.mkdir(parents=True, exist_ok=True)
    results, render_s = {}, {}
    t_all = time.perf_counter()
    for lens in LENSES:
        scene_path = BUILD / f"{lens}-{w}x{h}.json"
        scene_path.write_text(json.dumps(scene_dict(w, h, lens), indent=1) + "\n")
        for kind in ("random", "calibration"):
            check_prefix_plans(scene_path, kind, counts)
            full, s = dataset(scene_path, kind, counts[-1], a.workers)
            render_s[(lens, kind)] = s
            print(f"{lens} {kind}: {counts[-1]} views " + ("reused" if s is None else f"rendered in {s:.0f} s"),
                  flush=True)
            for n in counts:
                folder = full if n == counts[-1] else prefix(full, scene_path, kind, n)
                label = "planned" if kind == "calibration" else "random"
                for passes in PASSES[lens]:
                    results[(lens, label, n, passes)] = r = evaluate(folder, (w, h), passes,
                                                                     tangential=lens != "ideal")
                    print(f"  {n:3d} views, {passes} pass{'es' if passes > 1 else ''}: cells "
                          f"{100 * r['coverage']['share']:.0f} % (detected {100 * r['detected']['share']:.0f} %), "
                          f"frame max {_px(r['projection']['max_frame_px'])} px, aligned "
                          f"{_px(r['projection']['aligned']['max_frame_px'])} px, OpenCV RMS {r['rms']:.4f} px",
                          flush=True)
    t = table(results)
    ts = sigma_table(results)
    tt = tangential_table(results, counts)
    print("\n" + t + "\n\n|error| / sigma per parameter (OpenCV's stdDeviationsIntrinsics):\n" + ts
          + "\n\nthe ideal lens's principal point, with and without the tangential coefficients:\n" + tt)
    print(f"\n{time.perf_counter() - t_all:.0f} s in all")
    if documented_run(ap, a, ignore=("workers",)):
        write_table("benchmarks/calibration", "calibration_views", t)
        write_table("benchmarks/calibration", "calibration_views_sigma", ts)
        write_table("benchmarks/calibration", "calibration_views_tangential", tt)
        for kind, name in (("random", "coverage_random.png"), ("calibration", "coverage_planned.png")):
            shutil.copy2(BUILD / f"ideal-{w}x{h}-{kind}-20" / "coverage.png", IMAGES / name)
    key = {}
    for lens in LENSES:
        for label in ("random", "planned"):
            r = results[(lens, label, counts[1], PASSES[lens][-1])]
            key[f"{lens}_{label}_{counts[1]}_frame_max_px"] = r["projection"]["max_frame_px"]
            key[f"{lens}_{label}_{counts[1]}_aligned_frame_max_px"] = r["projection"]["aligned"]["max_frame_px"]
            key[f"{lens}_{label}_{counts[1]}_cells"] = r["coverage"]["share"]
    print(" ".join(f"{k}={'inf' if v is None else format(v, '.4f')}" for k, v in key.items()))


if __name__ == "__main__":
    main()
