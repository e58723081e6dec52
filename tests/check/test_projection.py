"""The projection block (``check.projection``, pure): the true error over the frame against
the predicted sigma, the covered region and the pass rule's two tests."""

import dataclasses

import numpy as np
import pytest

from dltlab import fields, scene_file
from dltlab.check import projection
from dltlab.core import project, refine
from dltlab.core.frames import pixel_to_comparator
from dltlab.core.resection import IOP_NAMES

W, H, PITCH = 960, 640, 0.01


def _scene(dist=None):
    """Discs over the central part of the frame only (the corners empty), on three depths."""
    cam = {"xp_mm": 0.03, "yp_mm": -0.02, "cx_mm": 7.0, "cy_mm": 7.03, "alpha_rad": 0.0,
           "X0": 0.1, "Y0": -0.2, "Z0": 3.0, "omega_deg": 5.0, "phi_deg": -4.0, "kappa_deg": 10.0,
           "width_px": W, "height_px": H, "pixel_pitch_mm": PITCH}
    if dist:
        cam["distortion"] = dist
    sc0 = scene_file.validate({"name": "p", "camera": cam, "targets": {"kind": "disc", "size": 0.02, "points": [
        {"id": k, "X": float(k % 3), "Y": float(k // 3 % 3), "Z": float(k // 9)} for k in range(18)]},
        "render": {"engine": "CYCLES", "seed": 0}}, "p")
    rng = np.random.default_rng(3)
    uv = fields.grid_px(7, 5, (250, 170), (77, 75), (10, 10), rng)
    X = fields.back_project(uv, rng.choice([2.6, 2.9, 3.2], len(uv)), sc0.iop, sc0.eop, W, H, PITCH, plane="depth",
                            dist=sc0.dist)
    data = dict(sc0.raw, targets={"kind": "disc", "size": 0.02, "points": fields.points_json(X)})
    return scene_file.validate(data, "projection test")


def _refined(sc, noise_mm=0.0005, free=IOP_NAMES, seed=0):
    xy = project(sc.points, sc.iop, sc.eop, sc.dist).xy
    xy = xy + np.random.default_rng(seed).normal(0, noise_mm, xy.shape)
    return refine(sc.points, xy, sc.iop, sc.eop, free_iop=free, dist=sc.dist)


def test_the_block_has_exactly_the_keys_asked_for_and_a_dense_grid():
    sc = _scene()
    pm = projection.projection_map(sc, _refined(sc), sc.iop, sc.eop, sc.dist, sc.points)
    block = pm.summary()
    assert set(block) == {"depth", "grid", "true_error_px", "predicted_sigma_px", "within_3sigma_fraction"}
    assert set(block["true_error_px"]) == {"max_frame", "rms_frame", "max_covered"}
    assert set(block["predicted_sigma_px"]) == {"max_frame", "max_covered"}
    nx, ny = block["grid"]
    assert nx >= 32 and ny >= 24 and pm.true_error_px.shape == (ny, nx)
    assert pm.u_px[0] == 0 and pm.u_px[-1] == W - 1 and pm.v_px[-1] == H - 1


def test_the_true_camera_recovered_is_off_by_nothing():
    """The recovered camera equal to the truth: zero error at every grid pixel and target,
    whatever the depth; the default depth is the targets' median along the optical axis."""
    sc = _scene()
    exact = dataclasses.replace(_refined(sc), iop=sc.iop, eop=sc.eop)
    pm = projection.projection_map(sc, exact, sc.iop, sc.eop, sc.dist, sc.points)
    assert pm.true_error_px.max() < 1e-9 and pm.target_error_px.max() < 1e-9
    axis = -sc.eop.R_image_to_ground[:, 2]
    assert pm.depth == pytest.approx(np.median((sc.points - sc.eop.centre) @ axis))
    far = projection.projection_map(sc, exact, sc.iop, sc.eop, sc.dist, sc.points, depth=50.0)
    assert far.depth == 50.0 and far.true_error_px.max() < 1e-9


def test_a_wrong_lens_is_wrong_in_the_corners_and_its_sigma_says_so():
    """k1 k2 freed on targets in the frame's centre: the recovered lens extrapolates into
    the empty corners, where the true error is largest, inside the hull it is small, and
    the predicted sigma grows with it: the error stays within 3 sigma on the grid."""
    sc = _scene({"k1": -0.2, "k2": 0.05})
    ref = _refined(sc, noise_mm=0.001, free=IOP_NAMES + ("k1", "k2"))
    pm = projection.projection_map(sc, ref, sc.iop, sc.eop, sc.dist, sc.points)
    corners = pm.true_error_px[[0, 0, -1, -1], [0, -1, 0, -1]]
    assert corners.min() > 3 * np.median(pm.true_error_px[pm.inside])
    assert pm.predicted_sigma_px[0, 0] > 3 * np.median(pm.predicted_sigma_px[pm.inside])
    assert pm.summary()["within_3sigma_fraction"] >= 0.9
    assert pm.inside.any() and not pm.inside[[0, 0, -1, -1], [0, -1, 0, -1]].any()


def test_the_covered_region_is_the_targets_hull():
    P = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]])
    pts = np.array([[5.0, 2.0], [0.0, 0.0], [10.0, 5.0], [11.0, 2.0], [5.0, -0.1]])
    assert projection.inside_convex(P, pts).tolist() == [True, True, True, False, False]
    sc = _scene()
    pm = projection.projection_map(sc, _refined(sc), sc.iop, sc.eop, sc.dist, sc.points)
    uv = np.column_stack([np.meshgrid(pm.u_px, pm.v_px)[0].ravel(), np.meshgrid(pm.u_px, pm.v_px)[1].ravel()])
    lo, hi = pm.targets_px.min(axis=0), pm.targets_px.max(axis=0)
    box = ((uv >= lo) & (uv <= hi)).all(axis=1).reshape(pm.inside.shape)
    assert (box | ~pm.inside).all()                        # inside the hull is inside the box
    assert pixel_to_comparator(pm.targets_px, W, H, PITCH).shape == (len(sc.points), 2)


def _map(err, sig, inside=None, t_err=0.001, t_sig=0.001):
    ny, nx = err.shape
    return projection.ProjectionMap(W, H, 1.0, np.linspace(0, W - 1, nx), np.linspace(0, H - 1, ny), err, sig,
                                    np.zeros(err.shape, bool) if inside is None else inside,
                                    np.zeros((3, 2)), np.full(3, t_err), np.full(3, t_sig), np.zeros((3, 2)))


def test_the_pass_rule_tests_the_sigma_and_the_covered_region():
    """Passes: every pixel within 3 sigma and the covered region within 3 RMS. Fails: a
    sigma too small for a tenth of the frame, or a covered point off by more than 3 RMS
    where its own sigma is smaller; a covered point within 3 of its own larger sigma passes
    (little redundancy)."""
    ok = _map(np.full((24, 32), 0.01), np.full((24, 32), 0.01))
    assert projection.failures(ok, 0.005) == []
    sig = np.full((24, 32), 0.01)
    sig[:3] = 0.001                                                # 12.5 % of the grid
    fails = projection.failures(_map(np.full((24, 32), 0.01), sig), 0.005)
    assert len(fails) == 1 and "within 3 predicted sigmas" in fails[0]
    fails = projection.failures(_map(np.full((24, 32), 0.01), np.full((24, 32), 0.01), t_err=0.02), 0.005)
    assert len(fails) == 1 and "inside the targets' hull off by 0.0200 px" in fails[0]
    assert projection.failures(_map(np.full((24, 32), 0.01), np.full((24, 32), 0.01), t_err=0.02, t_sig=0.01),
                               0.005) == []


def test_the_text_line():
    sc = _scene()
    line = projection.text(projection.projection_map(sc, _refined(sc), sc.iop, sc.eop, sc.dist, sc.points).summary())
    assert line.startswith("over the frame the recovered camera is off by at most ")
    assert "inside the targets' hull at most" in line


