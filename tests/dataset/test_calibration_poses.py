"""Calibration poses (pure): coverage of the frame on generated fields, the limits every
view keeps, determinism and prefixes, and bad options."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dltlab import lens
from dltlab import scene_file as scene_mod
from dltlab.core.frames import project_to_pixels
from dltlab.dataset import calibration_poses as cp
from dltlab.dataset import config
from dltlab.errors import InputError

ROOT = Path(__file__).resolve().parents[2]


def board_scene(rng, aperture=None):
    """A seeded single ChArUco board on the ground and a camera above it (OpenCV's distortion)."""
    sx, sy = int(rng.integers(5, 13)), int(rng.integers(4, 10))
    sq = float(rng.uniform(0.02, 0.05))
    W, H = [(640, 480), (800, 600), (1280, 720), (1024, 1024)][int(rng.integers(4))]
    c_mm = float(rng.uniform(3.0, 8.0))
    pitch = float(rng.uniform(0.002, 0.006)) * 1000 / W
    cam = {"xp_mm": float(rng.uniform(-0.02, 0.02)), "yp_mm": float(rng.uniform(-0.02, 0.02)), "cx_mm": c_mm,
           "cy_mm": c_mm * float(rng.uniform(0.99, 1.01)), "alpha_rad": 0.0, "X0": 0.0, "Y0": 0.0,
           "Z0": float(rng.uniform(1.5, 3.0)) * max(sx, sy) * sq, "omega_deg": 0.0, "phi_deg": 0.0,
           "kappa_deg": float(rng.uniform(-20, 20)), "width_px": W, "height_px": H, "pixel_pitch_mm": pitch}
    if rng.uniform() < 0.5:
        cam["distortion"] = {"k1": float(rng.uniform(-0.2, 0.05)), "k2": float(rng.uniform(0, 0.05))}
    if aperture:
        cam["aperture"] = aperture
    return {"name": "generated-board", "camera": cam,
            "targets": {"kind": "charuco", "dictionary": "DICT_4X4_250",
                        "boards": [{"squares_x": sx, "squares_y": sy, "square": sq, "marker": 0.75 * sq,
                                    "pose": {"X": -sx * sq / 2, "Y": sy * sq / 2, "Z": 0.0, "omega_deg": 180.0,
                                             "phi_deg": 0.0, "kappa_deg": 0.0}}]},
            "render": {"engine": "CYCLES", "seed": 0}, "origin": [0.0, 0.0, 0.0]}


def disc_field_scene(rng):
    """A seeded 3-D field of discs facing the declared camera, seen from above at an angle."""
    n = int(rng.integers(20, 40))
    pts = [{"id": i + 1, "X": float(x), "Y": float(y), "Z": float(z)}
           for i, (x, y, z) in enumerate(rng.uniform([-1, -1, 0], [1, 1, 0.5], (n, 3)))]
    return {"name": "generated-discs",
            "camera": {"xp_mm": 0.0, "yp_mm": 0.0, "cx_mm": 8.0, "cy_mm": 8.0, "alpha_rad": 0.0,
                       "X0": 0.3, "Y0": -1.0, "Z0": 5.0, "omega_deg": 11.0, "phi_deg": 3.0, "kappa_deg": 0.0,
                       "width_px": 640, "height_px": 480, "pixel_pitch_mm": 0.01},
            "targets": {"kind": "disc", "size": 0.04, "normal": "camera", "points": pts},
            "render": {"engine": "CYCLES", "seed": 0}, "origin": [0.0, 0.0, 0.0]}


def scene(d):
    return scene_mod.validate(d, "generated")


def observed(sc, eop):
    """(bool (N,), uv (N, 2)) by the one visibility rule, and facing within FACING_DEG."""
    proj = project_to_pixels(sc.points, sc.iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist)
    n = sc.target_normals()
    to_cam = eop.centre - sc.points
    cosang = np.einsum("ij,ij->i", to_cam, n) / np.linalg.norm(to_cam, axis=1) / np.linalg.norm(n, axis=1)
    return proj.visible & (cosang >= math.cos(math.radians(cp.FACING_DEG)) - 1e-12), proj


@pytest.mark.parametrize("make,seed", [(board_scene, 1), (board_scene, 2), (disc_field_scene, 3)])
def test_twenty_planned_views_cover_the_frame_corners_included(make, seed):
    sc = scene(make(np.random.default_rng(seed)))
    eops = cp.plan(sc, 20, seed=0)
    counts = cp.cell_counts([project_to_pixels(sc.points, sc.iop, e, sc.width_px, sc.height_px, sc.pitch_mm,
                                               sc.dist).uv[observed(sc, e)[0]] for e in eops],
                            sc.width_px, sc.height_px, cp.CELLS)
    assert (counts > 0).mean() >= 0.9, counts
    # the border cells (corners and edges) are observed about as often as the inner ones
    border = np.ones_like(counts, bool)
    border[1:-1, 1:-1] = False
    assert counts[[0, 0, -1, -1], [0, -1, 0, -1]].min() > 0, counts
    assert np.median(counts[border]) >= 0.5 * np.median(counts[~border]), counts


def test_every_planned_view_keeps_the_limits_and_varies_distance_tilt_and_roll():
    sc = scene(board_scene(np.random.default_rng(4)))
    c, e1, e2, n = cp.field_frame(sc)
    eops = cp.plan(sc, 26, seed=5, cells=(4, 3), max_tilt_deg=40.0)
    tilts, axes, dists, rolls, whole = [], [], [], [], []
    for e in eops:
        seen, _ = observed(sc, e)
        assert seen.sum() >= 6 and (seen.all() or seen.mean() >= cp.PARTIAL_SHARE)
        whole.append(bool(seen.all()))
        R = e.R_image_to_ground
        tilt = math.degrees(math.acos(np.clip(R[:, 2] @ n, -1, 1)))
        assert tilt <= 40.0 + 1e-6
        tilts.append(tilt)
        if tilt > 1:
            b = R.T @ n      # the board's normal in the camera frame: tilted about (-b_y, b_x)
            axes.append(math.degrees(math.atan2(b[0], -b[1])) % 180)
        dists.append(np.linalg.norm(e.centre - c))
        rolls.append(math.degrees(math.atan2(R[:, 0] @ e2, R[:, 0] @ e1)))
    assert max(tilts) > 39 and min(tilts) < 1
    # tilted about image x and about image y (and the diagonals)
    assert any(a < 10 or a > 170 for a in axes) and any(80 < a < 100 for a in axes)
    assert max(dists) / min(dists) > 1.8
    assert np.ptp(np.unwrap(np.radians(rolls))) > math.radians(60)
    assert any(whole) and not all(whole)       # whole boards, and views reaching past the frame's edge


def test_views_in_focus_under_an_aperture():
    d = board_scene(np.random.default_rng(6))
    d["camera"].pop("distortion", None)
    sc0 = scene(d)
    c, e1, e2, n = cp.field_frame(sc0)
    focus = 1.5 * cp.fill_distance(sc0, c, e1, e2)
    sc = scene(board_scene(np.random.default_rng(6), aperture={"f_number": 4.0, "focus_distance": focus}))
    eops = cp.plan(sc, 12, seed=0, cells=(4, 3))
    for e in eops:
        seen, _ = observed(sc, e)
        blur = lens.blur_diameter_px(lens.depth(sc.points[seen], e), 4.0, focus, sc.iop, sc.pitch_mm)
        assert blur.max() <= cp.MAX_BLUR_PX
    # without the limit some of the same candidates would be out of focus
    free = cp.Candidates(sc0, (4, 3), 45.0, 6, 0)
    worst = max(lens.blur_diameter_px(lens.depth(sc.points, e), 4.0, focus, sc.iop, sc.pitch_mm).max()
                for e in free.eops)
    assert worst > cp.MAX_BLUR_PX


def test_plans_are_deterministic_prefixes_and_follow_the_seed():
    sc = scene(disc_field_scene(np.random.default_rng(7)))
    a = cp.plan(sc, 12, seed=1, cells=(4, 3))
    cp._plan.cache_clear()
    assert cp.plan(sc, 12, seed=1, cells=(4, 3)) == a
    assert cp.plan(sc, 5, seed=1, cells=(4, 3)) == a[:5]
    assert cp.plan(sc, 12, seed=2, cells=(4, 3)) != a
    # the dataset's plan is the planner's, view by view
    cfg = {"poses": "calibration", "views": 12, "seed": 1, "min_visible": 6, "cells": [4, 3],
           "pose_options": {"max_tilt_deg": 45.0}}
    assert [config.plan(sc, cfg, v) for v in range(12)] == [(e, 0) for e in a]


@pytest.mark.parametrize("kw,words", [
    ({"max_tilt_deg": 90.0}, "--max-tilt-deg must be at least 0 and below 90"),
    ({"max_tilt_deg": -1.0}, "--max-tilt-deg must be at least 0 and below 90"),
    ({"max_tilt_deg": float("nan")}, "--max-tilt-deg must be at least 0 and below 90"),
    ({"cells": "0x6"}, "--cells must be NXxNY with two positive integers"),
    ({"cells": "8x-2"}, "--cells must be NXxNY with two positive integers"),
    ({"cells": "8"}, "--cells must be NXxNY with two positive integers"),
    ({"cells": "eightxsix"}, "--cells must be NXxNY with two positive integers"),
    ({"cells": "100x100"}, f"--cells 100x100: at most {cp.MAX_CELLS} cells"),
    ({"cells": "1x700"}, "no more than the frame's pixels along each axis"),
])
def test_bad_planner_options_are_refused(kw, words):
    sc = scene_mod.load(ROOT / "tests" / "data" / "small-discs.json")
    with pytest.raises(InputError) as e:
        cp.plan(sc, 3, 0, **kw)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_more_views_than_the_limits_allow_are_refused():
    sc = scene(board_scene(np.random.default_rng(8)))
    cands = cp.Candidates(sc, (2, 2), 45.0, len(sc.points), 0)   # every view must hold the whole board
    total = len(cands.eops)
    assert 0 < total < 2 * 2 * len(cp.DISTANCES) * len(cp.tilt_classes(45.0)) * len(cp.ROLLS_DEG)
    assert len(set(cp.choose(cands, total))) == total
    with pytest.raises(InputError, match=f"the field allows {total} calibration views under these limits"):
        cp.choose(cands, total + 1)


def test_a_pair_of_boards_is_planned_from_the_side_it_faces():
    sc = scene_mod.load(ROOT / "scenes" / "charuco-pair.json")
    c, _, _, n = cp.field_frame(sc)
    assert n @ (sc.eop.centre - c) > 0
    for e in cp.plan(sc, 8, 0, cells=(4, 3)):
        seen, _ = observed(sc, e)
        assert seen.sum() >= 6
        assert (e.centre - c) @ n > 0


def test_settings_record_the_tilt_and_cells_only_when_not_the_default(tmp_path):
    p = tmp_path / "s.json"
    p.write_text(json.dumps(disc_field_scene(np.random.default_rng(9))))
    _, cfg = config.settings(p, 4, "calibration", 0, 6, {})
    assert cfg["pose_options"] == {"max_tilt_deg": 45.0} and "cells" not in cfg
    _, cfg = config.settings(p, 4, "random", 0, 6, {}, cells="4x3")
    assert cfg["cells"] == [4, 3] and cfg["pose_options"] == {} and config.cells(cfg) == (4, 3)
    with pytest.raises(InputError, match="--max-tilt-deg"):
        config.settings(p, 4, "random", 0, 6, {"max_tilt_deg": 95.0})


def test_vary_iop_views_keep_the_plan_and_their_own_intrinsics(tmp_path):
    p = tmp_path / "s.json"
    p.write_text(json.dumps(board_scene(np.random.default_rng(10))))
    sc, cfg = config.settings(p, 6, "calibration", 3, 6, {}, vary_iop=True, cells="4x3")
    want = cp.plan(sc, 6, 3, (4, 3))
    for v in range(6):
        vi = config.view_intrinsics(sc, cfg, v)
        assert vi is not None and vi[0] != sc.iop
        assert config.plan(sc, cfg, v, vi) == (want[v], 0)


def test_an_empty_candidate_set_says_so():
    sc = scene(board_scene(np.random.default_rng(11)))
    cands = cp.Candidates(sc, (2, 2), 45.0, len(sc.points) + 1, 0)
    with pytest.raises(InputError, match="the field allows no calibration view under these limits"):
        cp.choose(cands, 1)
