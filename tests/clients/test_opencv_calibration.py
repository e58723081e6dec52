"""OpenCV's camera calibration as a client of dltlab's renders: ChArUco views of a distorted
camera (Blender's custom OSL camera renders the lens exactly per pixel), dltlab's refined
corners, ``cv2.calibrateCameraExtended`` with the standard 5-coefficient model, against the
truth, in units of OpenCV's own predicted sigma (``stdDeviationsIntrinsics``). The scene,
the poses and the calibration are ``benchmarks/calibration_truth.py``'s, at 640 x 400 px
(the same field of view), fixed 16 samples, 15 views of a 9 x 6 board of 40 mm, k1 -0.2.

Measured (this 2-core machine, about 35 s): OpenCV recovers the principal point and the
five coefficients within 2 of its sigma (cx 0.57, cy 0.94, k1 1.35, k2 1.51, p1 1.34,
p2 0.79, k3 1.99), but not the focal lengths: fx +0.292 px (sigma 0.066, 4.41), fy +0.297 px
(sigma 0.065, 4.56). OpenCV's sigma is not what fails: on the same corners' true
projections it is exact (every parameter within 1.9 of its sigma, 7e-5 px or less for K),
and with Gaussian noise of the corners' RMS against the truth (0.026 px) added it holds
(largest ratio 1.64, cy; the control test). dltlab's corners fit the model to 0.0143 px
RMS, less than their 0.026 px against the truth: the rest is a systematic error under
distortion that the calibration absorbs, mostly into the focal lengths. The pattern
alignment fits a homography to a patch the lens bends, and pulls the corners towards the
image centre by 0.01-0.04 px (``detect.charuco``). Without distortion, 8 of the
benchmark's poses at 1280 x 800 give fx within 0.1 of its sigma, with distortion 5.4
(docs/benchmarks/calibration.md). So the one-pass focal-length test is
an xfail(strict=True) with these numbers; at 40 views of 1280 x 800 the ratio is 17.

Two passes (calibrate, detect again in that calibration's lens: each corner refined in
undistorted pixels, ``detect_charuco(..., undistort=(K, dist))``; calibrate again) remove
the pull: measured fx 0.00, fy 0.10, cx 0.07, cy 0.11, k1 1.20, k2 1.19, p1 0.90, p2 0.37,
k3 1.19 of OpenCV's sigma, reprojection RMS 0.0134 px. That is the issue's client test.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("bpy")
pytestmark = [pytest.mark.blender, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]
VIEWS = 15
SIGMAS = 4.0


def _benchmark():
    spec = importlib.util.spec_from_file_location("calibration_truth", ROOT / "benchmarks" / "calibration_truth.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    from dltlab import scene_file

    ct = _benchmark()
    sc = scene_file.validate(ct.scene_dict(640, 400, render={"samples": 16}, board=(9, 6, 0.04, 0.03)), "client")
    assert sc.dist is not None and sc.blender_camera == "custom"
    rng = np.random.default_rng(7)
    eops = [ct.random_eop(rng, sc)[0] for _ in range(VIEWS)]
    paths, _ = ct.render_views(sc, eops, tmp_path_factory.mktemp("views"))
    views, counts, _, _ = ct.detect_views(sc, paths, eops, np.random.default_rng(8))
    t, _ = ct.truth(sc)
    size = (sc.width_px, sc.height_px)
    fits = {w: ct.calibrate(views, w, size) for w in ("dltlab", "exact", "noise")}
    # a user's second pass: the corners refined again in the first calibration's lens
    fits["dltlab2"] = ct.calibrate(ct.second_pass(sc, paths, fits["dltlab"][0]), "dltlab2", size)
    return ct, t, fits, views, counts


def _ratio(ct, t, est, sigma):
    ratio = np.abs(est - t) / sigma
    return ratio, "  ".join(f"{k} {e - v:+.3g} (sigma {s:.2g}, {r:.2f})"
                            for k, e, v, s, r in zip(ct.NAMES, est, t, sigma, ratio))


def test_the_views_are_a_calibration_and_the_corners_fit(calibration):
    ct, t, fits, views, counts = calibration
    n = sum(len(v["dltlab"][1]) for v in views)
    assert n >= 0.9 * VIEWS * 40 and counts["benchmark"] <= 0.02 * counts["found"]
    assert fits["dltlab"][2] < 0.05, fits["dltlab"][2]           # reprojection RMS, px


def test_opencvs_sigma_holds_for_random_corner_errors(calibration):
    """The controls: the true projections of dltlab's corners are reproduced exactly; with
    Gaussian noise of dltlab's RMS added, every parameter is within SIGMAS."""
    ct, t, fits, views, counts = calibration
    est, sigma, rms = fits["exact"]
    assert np.all(np.abs(est[:4] - t[:4]) < 0.01) and np.all(np.abs(est[4:] - t[4:]) < 1e-4), est - t
    ratio, report = _ratio(ct, t, *fits["noise"][:2])
    assert ratio.max() < SIGMAS, report


def test_opencv_recovers_the_principal_point_and_the_distortion_within_its_sigma(calibration):
    ct, t, fits, views, counts = calibration
    ratio, report = _ratio(ct, t, *fits["dltlab"][:2])
    assert ratio[2:].max() < SIGMAS, report


@pytest.mark.xfail(strict=True, reason="measured fx 4.41, fy 4.56 of OpenCV's sigma (+0.29 px): dltlab's corners "
                                       "are biased under distortion in one pass (module docstring)")
def test_one_pass_focal_lengths_within_its_sigma(calibration):
    ct, t, fits, views, counts = calibration
    ratio, report = _ratio(ct, t, *fits["dltlab"][:2])
    assert ratio[:2].max() < SIGMAS, report


def test_two_passes_recover_k_and_the_distortion_within_its_sigma(calibration):
    """The issue's client test: with the corners refined again in the first calibration's
    lens (no truth used), OpenCV recovers K and the five coefficients within SIGMAS of its
    own sigma."""
    ct, t, fits, views, counts = calibration
    ratio, report = _ratio(ct, t, *fits["dltlab2"][:2])
    assert ratio.max() < SIGMAS, report


def test_the_lens_is_the_declared_one_not_a_near_miss(calibration):
    ct, t, fits, views, counts = calibration
    est = fits["dltlab"][0]
    # k1 to 1 %, the focal lengths to 0.1 %, the principal point to 1 px
    assert abs(est[4] - t[4]) < 0.01 * abs(t[4])
    assert np.all(np.abs(est[:2] - t[:2]) < 1e-3 * t[:2]) and np.all(np.abs(est[2:4] - t[2:4]) < 1.0)
