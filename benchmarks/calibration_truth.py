"""OpenCV's calibration measured against the truth: ChArUco views of a distorted camera,
rendered in-process with bpy (Blender's custom OSL camera renders the lens exactly per
pixel), the corners detected, and ``cv2.calibrateCameraExtended`` run on them with the
standard 5-coefficient model (k1 k2 p1 p2 k3) at 5, 10, 20 and 40 views (the first N of
one seeded sequence).

The camera: 1280 x 800 px of 3 um (scaled with --width), fx 1333.3, fy 1337.3 px, the
principal point off the centre, k1 -0.2, k2 0.05, p1 0.001, p2 -0.0008, k3 0: the frame's
corners are displaced by about 40 px. The board: one ChArUco board of 12 x 9 squares of
30 mm (DICT_4X4_250), lying on the ground. Each view is a random pose as a calibration
engineer takes them: the camera 0.45-0.8 m from the board, its axis tilted 10-50 degrees
from the board's normal, any azimuth and roll, aimed at a point up to 8 cm off the board's
centre; a pose is redrawn until at least MIN_IN_VIEW of the corners are in the frame,
MARGIN_PX inside its edges, and the scene (with its distortion) validates. Default render
settings (``scene_file.sampling``).

Corners: dltlab's (``detect_charuco``, pattern alignment) and OpenCV's own
(``CharucoDetector``, ``det.raw_uv``, biased by about half a pixel: docs/benchmarks/detection.md,
"ChArUco corners"). A calibration user has no true camera, so dltlab's consistency test (a board's
image is a homography) cannot be given the lens; it is skipped (CONSISTENCY_FLOOR_PX set to
infinity for the benchmark's detection: a floor of 3 px still refused 11 good corners of 264
on 3 views, the outermost, which matter most for the distortion). The corners that do not
converge near OpenCV's are still refused. The benchmark also counts what the default test
(floor 0.1 px, no lens) and the test given the true lens (``undistort=(K, dist)``) would
refuse on the same views.

Truth in OpenCV's terms: K from ``core.frames.opencv_camera`` (first pixel centre at 0, as
OpenCV's), the coefficients as the scene declares them. For each view count and each of
fx, fy, cx, cy, k1, k2, p1, p2, k3 it prints OpenCV's error against the truth, its own
sigma (``stdDeviationsIntrinsics``) and the ratio; then plots |error| and sigma against
the number of views (``docs/images/calibration_truth.png``). Two controls on
dltlab's corners: their true projections ("exact", which OpenCV must reproduce to
rounding) and the true projections plus Gaussian noise of dltlab's RMS against the truth
("noise", where OpenCV's sigma must hold), so that what is left between them and dltlab's
corners is the corners' systematic error. Under distortion dltlab's single pass is biased
(a homography fitted to a patch the lens bends pulls the corners towards the centre), so
the benchmark also runs the two passes a user would: calibrate, detect again with that
calibration's lens (``detect_charuco(..., undistort=(K, dist))`` refines each corner in
undistorted pixels and distorts it back), calibrate again ("dltlab2"; no truth used). The
last line: ``max_abs_error_over_sigma_40_views=...`` (dltlab's two passes); the line
before it gives the single pass. A run with the default arguments (any --plot) writes the
tables of dltlab's two passes, its single pass, OpenCV's corners and the noise control into
docs/benchmarks/calibration.md (``_docs.write_table``).

    python benchmarks/calibration_truth.py [--views 5 10 20 40] [--width 1280] [--seed 0]
"""

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from dltlab import boards, scene_file
from dltlab.core import Eop
from dltlab.core.frames import opencv_camera, project_to_pixels
from dltlab.core.rotation import frame_from_z, opk_from_rotation
from dltlab.detect import charuco, read_image
from dltlab.detect.charuco import detect_charuco

ROOT = Path(__file__).resolve().parents[1]
PLOT = ROOT / "docs" / "images" / "calibration_truth.png"
NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
CORNERS = {"dltlab": "dltlab's refined corners", "dltlab2": "dltlab's corners refined again in the lens of "
                                                                     "the first calibration (two passes)",
           "opencv": "OpenCV's CharucoDetector corners",
           "exact": "control: the true projections of dltlab's corners",
           "noise": "control: the true projections + Gaussian noise of dltlab's RMS"}
DIST = {"k1": -0.2, "k2": 0.05, "p1": 0.001, "p2": -0.0008, "k3": 0.0}
MIN_IN_VIEW = 0.9        # of the board's corners in the frame, MARGIN_PX inside its edges
MARGIN_PX = 12
BENCH_FLOOR_PX = float("inf")   # the consistency test skipped: a user has no lens to give it
CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)


def scene_dict(width=1280, height=800, render=None, dist=None, board=(12, 9, 0.03, 0.022)):
    """The distorted camera and one board (squares x, y, square, marker, m); the pose is
    replaced per view (``random_eop``). The field of view does not depend on ``width``."""
    pitch = 0.003 * 1280 / width
    sx, sy, sq, mk = board
    return {
        "name": "calibration-truth",
        "description": f"one {sx} x {sy} ChArUco board of {sq * 1000:g} mm on the ground, a distorted camera",
        "camera": {"xp_mm": 0.036, "yp_mm": -0.024, "cx_mm": 4.0, "cy_mm": 4.012, "alpha_rad": 0.0,
                   "X0": 0.0, "Y0": 0.0, "Z0": 0.6, "omega_deg": 0.0, "phi_deg": 0.0, "kappa_deg": 0.0,
                   "width_px": width, "height_px": height, "pixel_pitch_mm": pitch,
                   "distortion": dict(DIST if dist is None else dist)},
        "targets": {"kind": "charuco", "dictionary": "DICT_4X4_250",
                    "boards": [{"squares_x": sx, "squares_y": sy, "square": sq, "marker": mk,
                                "pose": {"X": -sx * sq / 2, "Y": sy * sq / 2, "Z": 0.0,
                                         "omega_deg": 180.0, "phi_deg": 0.0, "kappa_deg": 0.0}}]},
        "render": {"engine": "CYCLES", "seed": 0, **(render or {})},
        "origin": [0.0, 0.0, 0.0],
    }


def _look_at_eop(centre, target, roll):
    R = frame_from_z(centre - target, [0.0, 1.0, 0.0])
    c, s = np.cos(roll), np.sin(roll)
    R = R @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return Eop(*centre.tolist(), *(float(a) for a in opk_from_rotation(R)))


def _in_view(sc, eop):
    uv = project_to_pixels(sc.points, sc.iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist).uv
    with np.errstate(invalid="ignore"):
        ok = ((uv[:, 0] >= MARGIN_PX) & (uv[:, 0] <= sc.width_px - 1 - MARGIN_PX)
              & (uv[:, 1] >= MARGIN_PX) & (uv[:, 1] <= sc.height_px - 1 - MARGIN_PX))
    return ok.mean()


def random_eop(rng, sc, distance=(0.45, 0.8)):
    """One view (Eop) and its tilt (deg): see the module docstring. Redrawn until it is in view
    and the scene validates with it."""
    while True:
        tilt = np.radians(rng.uniform(10, 50))
        azimuth = rng.uniform(-np.pi, np.pi)
        d = rng.uniform(*distance)
        target = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08), 0.0])
        centre = target + d * np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                                        np.cos(tilt)])
        eop = _look_at_eop(centre, target, rng.uniform(-np.pi, np.pi))
        if _in_view(sc, eop) < MIN_IN_VIEW:
            continue
        data = copy.deepcopy(sc.raw)
        data["camera"].update(X0=eop.X0, Y0=eop.Y0, Z0=eop.Z0, omega_deg=float(np.degrees(eop.omega_rad)),
                              phi_deg=float(np.degrees(eop.phi_rad)), kappa_deg=float(np.degrees(eop.kappa_rad)))
        try:
            scene_file.validate(data, "view")
        except Exception:  # noqa: BLE001 - any refusal: draw again
            continue
        axis = -eop.R_image_to_ground[:, 2]
        return eop, float(np.degrees(np.arccos(-axis[2])))


def render_views(sc, eops, folder):
    """Render every view in-process (one Blender scene, only the camera moves). Returns the
    PNG paths and the render seconds."""
    from dltlab.blender import build, render

    bscene, cam = build.fresh_scene(sc)
    paths, seconds = [], 0.0
    for k, eop in enumerate(eops):
        build.move_camera(cam, eop, sc)
        p = Path(folder) / f"{k:03d}.png"
        seconds += render.render_still(bscene, p)
        paths.append(p)
    return paths, seconds


def truth(sc):
    K, _, _ = opencv_camera(sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm)
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2], *sc.dist.opencv()[:5]]), K


def detect_views(sc, paths, eops, rng, floor=BENCH_FLOOR_PX):
    """Per view: {corners: (obj, img)} for dltlab's corners, OpenCV's, and two controls on
    dltlab's corners: their true projections ("exact") and the true projections plus
    Gaussian noise of dltlab's RMS against the truth per axis ("noise"); the refusal counts
    of the benchmark's detection, the default test and the test given the true lens; the
    dltlab corners' errors against the truth (N, 2) and their offsets from the principal
    point (N, 2)."""
    b = sc.boards[0]
    board_xy = boards.corners_board(b)
    _, K = truth(sc)
    true_lens = (K, sc.dist)
    views, counts, errs, radii = [], {"benchmark": 0, "default": 0, "true lens": 0, "found": 0}, [], []
    dets = []
    for p, eop in zip(paths, eops):
        img = read_image(p)
        saved = charuco.CONSISTENCY_FLOOR_PX
        try:
            charuco.CONSISTENCY_FLOOR_PX = floor
            det = detect_charuco(img, sc.boards, sc.dictionary, sc.ids)
        finally:
            charuco.CONSISTENCY_FLOOR_PX = saved
        counts["benchmark"] += len(det.excluded)
        counts["default"] += len(detect_charuco(img, sc.boards, sc.dictionary, sc.ids).excluded)
        counts["true lens"] += len(detect_charuco(img, sc.boards, sc.dictionary, sc.ids, undistort=true_lens).excluded)
        counts["found"] += len(det.raw_uv)
        tr = project_to_pixels(sc.points, sc.iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist).uv
        ids = np.array(det.ids, int)
        errs.append(det.uv - tr[ids])
        radii.append(tr[ids] - K[:2, 2])
        dets.append((det, tr))
    sigma_xy = np.sqrt((np.concatenate(errs) ** 2).mean(axis=0))
    for det, tr in dets:
        v = {}
        exact = tr[np.array(det.ids, int)]
        for name, ids, uv in (("dltlab", det.ids, det.uv),
                              ("opencv", list(det.raw_uv), [det.raw_uv[i] for i in det.raw_uv]),
                              ("exact", det.ids, exact),
                              ("noise", det.ids, exact + rng.normal(0.0, 1.0, exact.shape) * sigma_xy)):
            local = np.array(ids, int) - b["first_corner_id"]
            obj = np.column_stack([board_xy[local], np.zeros(len(local))]).astype(np.float32)
            v[name] = (obj.reshape(-1, 1, 3), np.asarray(uv, np.float64).astype(np.float32).reshape(-1, 1, 2))
        views.append(v)
    return views, counts, np.concatenate(errs), np.concatenate(radii)


def second_pass(sc, paths, est):
    """dltlab's corners refined in undistorted pixels through the lens ``est`` of a first
    calibration (a user's two passes: no truth used): [{"dltlab2": (obj, img)}] per view."""
    b = sc.boards[0]
    board_xy = boards.corners_board(b)
    K = np.array([[est[0], 0.0, est[2]], [0.0, est[1], est[3]], [0.0, 0.0, 1.0]])
    out = []
    for p in paths:
        det = detect_charuco(read_image(p), sc.boards, sc.dictionary, sc.ids, undistort=(K, est[4:9]))
        local = np.array(det.ids, int) - b["first_corner_id"]
        obj = np.column_stack([board_xy[local], np.zeros(len(local))]).astype(np.float32)
        out.append({"dltlab2": (obj.reshape(-1, 1, 3), det.uv.astype(np.float32).reshape(-1, 1, 2))})
    return out


def calibrate(views, which, size):
    """OpenCV's 5-coefficient calibration of the views: (estimate (9,), sigma (9,), rms px)."""
    obj = [v[which][0] for v in views]
    img = [v[which][1] for v in views]
    rms, K, d, _, _, std_i, _, _ = cv2.calibrateCameraExtended(obj, img, size, None, None, flags=0,
                                                                criteria=CRITERIA)
    d = d.ravel()
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2], *d[:5]]), std_i.ravel()[:9], rms


def table(results, t, which):
    lines = [f"{CORNERS[which]}: OpenCV's error against the truth, its sigma, |error| / sigma",
             f"{'views':>5} {'rms px':>7}  " + "  ".join(f"{n:>27}" for n in NAMES)]
    for n_views, (est, sig, rms) in results.items():
        e = est - t
        lines.append(f"{n_views:5d} {rms:7.4f}  " + "  ".join(
            f"{ei:+10.3e} {si:9.2e} {abs(ei) / si:6.2f}" for ei, si in zip(e, sig)))
    return "\n".join(lines)


def plot(res, t, path):
    import matplotlib
    import matplotlib.ticker
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 3, figsize=(12, 10), sharex=True)
    for k, (ax, name) in enumerate(zip(axes.ravel(), NAMES)):
        for which, colour in (("dltlab", "C0"), ("dltlab2", "C2"), ("opencv", "C3"), ("noise", "0.5")):
            n = list(res[which])
            err = [abs(res[which][v][0][k] - t[k]) for v in n]
            sig = [res[which][v][1][k] for v in n]
            ax.plot(n, err, "o-", color=colour, label=f"|error|, {which}")
            ax.plot(n, sig, "s--", color=colour, alpha=0.6, label=f"sigma, {which}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(n, [str(v) for v in n])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_title(name + (" (px)" if k < 4 else ""))
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("views")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("OpenCV's calibrateCameraExtended against the truth (rendered ChArUco views, k1 = -0.2)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, nargs="+", default=[5, 10, 20, 40])
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", type=Path, default=PLOT)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    height = a.width * 5 // 8
    sc = scene_file.validate(scene_dict(a.width, height), "calibration-truth")
    t, K = truth(sc)
    rng = np.random.default_rng(a.seed)
    poses = [random_eop(rng, sc) for _ in range(max(a.views))]
    eops, tilts = [p[0] for p in poses], np.array([p[1] for p in poses])
    corner = np.array([[0.0, 0.0]])
    from dltlab.detect.charuco import undistorter
    shift = np.linalg.norm(undistorter(K, sc.dist)(corner) - corner)
    print(f"{sc.width_px}x{sc.height_px}, fx {t[0]:.2f} fy {t[1]:.2f} cx {t[2]:.2f} cy {t[3]:.2f} px, "
          f"k1 k2 p1 p2 k3 = {t[4:].tolist()}: the frame's corner pixel is {shift:.1f} px from its undistorted "
          f"position; {len(eops)} views, tilts {tilts.min():.0f}-{tilts.max():.0f} deg (median {np.median(tilts):.0f})")
    with tempfile.TemporaryDirectory() as tmp:
        paths, render_s = render_views(sc, eops, tmp)
        t1 = time.perf_counter()
        views, counts, err, rad = detect_views(sc, paths, eops, np.random.default_rng(a.seed + 1))
        detect_s = time.perf_counter() - t1
        size = (sc.width_px, sc.height_px)
        res = {w: {n: calibrate(views[:n], w, size) for n in a.views} for w in CORNERS if w != "dltlab2"}
        t2 = time.perf_counter()
        res["dltlab2"] = {n: calibrate(second_pass(sc, paths[:n], res["dltlab"][n][0]), "dltlab2", size)
                          for n in a.views}
        second_s = time.perf_counter() - t2
    print(f"rendered {len(paths)} views in {render_s:.1f} s (render calls), detection {detect_s:.1f} s; "
          f"OpenCV found {counts['found']} corners; refused {counts['benchmark']} with the consistency test "
          f"skipped (did not converge); the test would refuse {counts['default']} at the default (no lens, "
          f"{charuco.CONSISTENCY_FLOOR_PX} px), {counts['true lens']} given the true lens")
    r = np.linalg.norm(rad, axis=1)
    radial = (err * rad).sum(axis=1) / r
    outer = r > np.median(r)
    print(f"dltlab's corners against the truth: RMS {np.sqrt((err ** 2).sum(axis=1).mean()):.4f} px, mean "
          f"({err[:, 0].mean():+.4f}, {err[:, 1].mean():+.4f}), radial mean {radial.mean():+.4f} (outer half "
          f"{radial[outer].mean():+.4f}, inner half {radial[~outer].mean():+.4f}) px")
    print(f"second pass (each view count's views detected again in its first calibration's lens): {second_s:.1f} s")
    res = {w: res[w] for w in CORNERS}
    print("truth: " + "  ".join(f"{n} {v:.6g}" for n, v in zip(NAMES, t)))
    for w in res:
        print()
        print(table(res[w], t, w))
    plot(res, t, a.plot)
    n = max(a.views)
    worst = {w: float(np.max(np.abs(res[w][n][0] - t) / res[w][n][1])) for w in res}
    print(f"\nplot: {a.plot}; total {time.perf_counter() - t0:.1f} s")
    for w in ("exact", "noise", "opencv", "dltlab"):
        print(f"max_abs_error_over_sigma_{n}_views_{w}={worst[w]:.2f}")
    print(f"max_abs_error_over_sigma_{n}_views={worst['dltlab2']:.2f}")
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a, ignore=("plot",)):
        write_table("benchmarks/calibration", "calibration-two-passes", docs_table(res["dltlab2"], t))
        write_table("benchmarks/calibration", "calibration-one-pass", docs_table(res["dltlab"], t))
        write_table("benchmarks/calibration", "calibration-opencv", docs_table(res["opencv"], t))
        write_table("benchmarks/calibration", "calibration-noise", docs_table(res["noise"], t))
    return 0


def docs_table(results, t):
    """``table``'s figures as docs/benchmarks/calibration.md shows them: per view count the
    reprojection RMS and, per parameter, error ± OpenCV's sigma (|error| / sigma), the ratio
    in bold above 4."""
    from _docs import markdown_table

    rows = []
    for n_views, (est, sig, rms) in results.items():
        cells = []
        for k, (ei, si) in enumerate(zip(est - t, sig)):
            r = f"{abs(ei) / si:.1f}"
            r = f"**{r}**" if abs(ei) / si > 4 else r
            cells.append(f"{ei:+.3f} ± {si:.3f} ({r})" if k < 4 else f"{ei:+.1e} ± {si:.1e} ({r})")
        rows.append([n_views, f"{rms:.4f}", *cells])
    return markdown_table(["views", "RMS px", *NAMES], rows)


if __name__ == "__main__":
    sys.exit(main())
