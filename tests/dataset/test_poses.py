"""Dataset camera poses (pure): look-at frames, determinism, and each kind's geometry."""

import math
from pathlib import Path

import numpy as np
import pytest

from dltlab import scene_file as scene_mod
from dltlab.core import rotation_from_opk
from dltlab.dataset import config, poses
from dltlab.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"


def test_look_at_points_the_camera_at_the_target(rng):
    for _ in range(50):
        c, t = rng.uniform(-100, 100, 3), rng.uniform(-100, 100, 3)
        up = rng.normal(size=3)
        roll = rng.uniform(-math.pi, math.pi)
        R = poses.look_at(c, t, up, roll)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        view = (t - c) / np.linalg.norm(t - c)
        np.testing.assert_allclose(-R[:, 2], view, atol=1e-12)          # the camera looks down -z
        R0 = poses.look_at(c, t, up, 0.0)
        up_in_plane = up - (up @ view) * view
        np.testing.assert_allclose(R0[:, 1], up_in_plane / np.linalg.norm(up_in_plane), atol=1e-12)
        # the roll turns the image axes about the viewing axis by roll
        assert math.atan2(R0[:, 1] @ R[:, 0], R0[:, 0] @ R[:, 0]) == pytest.approx(roll, abs=1e-9)
    with pytest.raises(InputError, match="its own centre"):
        poses.look_at([1, 2, 3], [1, 2, 3], [0, 0, 1])


def test_look_at_with_the_up_hint_along_the_view_still_gives_a_rotation():
    R = poses.look_at([0, 0, 10], [0, 0, 0], [0, 0, 1])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=1e-12)


def test_poses_depend_only_on_seed_view_and_attempt():
    sc = scene_mod.load(SMALL)
    a = poses.pose("random", sc, 3, 10, seed=5, attempt=1)
    b = poses.pose("random", sc, 3, 10, seed=5, attempt=1)
    assert a == b
    assert poses.pose("random", sc, 4, 10, seed=5, attempt=1) != a
    assert poses.pose("random", sc, 3, 10, seed=6, attempt=1) != a
    assert poses.pose("random", sc, 3, 10, seed=5, attempt=2) != a


def test_random_poses_stay_in_their_box_and_look_at_the_field():
    sc = scene_mod.load(SMALL)
    centroid = sc.points.mean(0)
    for v in range(30):
        e = poses.pose("random", sc, v, 30, seed=1, box=2.0, jitter=0.0, roll_deg=0.0)
        assert np.all(np.abs(e.centre - sc.eop.centre) <= 2.0)
        view = (centroid - e.centre) / np.linalg.norm(centroid - e.centre)
        np.testing.assert_allclose(-rotation_from_opk(e.omega_rad, e.phi_rad, e.kappa_rad)[:, 2], view, atol=1e-9)


def test_unknown_pose_kind_is_refused():
    with pytest.raises(InputError, match="unknown pose kind"):
        poses.pose("spiral", scene_mod.load(SMALL), 0, 1, 0)


def test_strip_spacing_is_the_forward_overlap_of_the_footprint():
    sc = scene_mod.load(ROOT / "scenes" / "seed-exp1.json")
    height = abs(sc.eop.Z0 - sc.points.mean(0)[2])
    foot_x = sc.width_px * sc.pitch_mm / sc.iop.cx * height
    es = [poses.pose("strip", sc, v, 4, 0, overlap=0.7) for v in range(4)]
    steps = np.linalg.norm(np.diff([e.centre for e in es], axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.3 * foot_x, rtol=1e-9)
    with pytest.raises(InputError, match="overlaps"):
        poses.pose("strip", sc, 0, 4, 0, overlap=1.0)



def test_orbit_and_strip_poses_see_the_field():
    sc = scene_mod.load(SMALL)
    cfg = {"poses": "orbit", "views": 8, "seed": 0, "min_visible": 6, "pose_options": {}}
    centres = [config.plan(sc, cfg, v)[0].centre for v in range(8)]
    c = sc.points.mean(0)
    r = [np.hypot(*(x - c)[:2]) for x in centres]
    assert np.ptp(r) < 1e-9 and len({round(float(np.arctan2(*(x - c)[1::-1])), 6) for x in centres}) == 8
    seed_sc = scene_mod.load(ROOT / "scenes" / "seed-exp1.json")
    cfg = {"poses": "strip", "views": 3, "seed": 0, "min_visible": 6, "pose_options": {"overlap": 0.95}}
    strip = [config.plan(seed_sc, cfg, v)[0] for v in range(3)]
    steps = np.diff([e.centre for e in strip], axis=0)
    np.testing.assert_allclose(steps[1], steps[0], atol=1e-9)       # evenly spaced along the strip
    assert all(abs(e.kappa_rad - seed_sc.eop.kappa_rad) < 1e-12 for e in strip)
    cfg = {"poses": "random", "views": 10, "seed": 3, "min_visible": 6, "pose_options": {"angle_deg": 2.0, "box": 1.0}}
    for v in range(10):
        e = config.plan(sc, cfg, v)[0]
        assert np.all(np.abs(np.degrees(e.as_array()[3:] - sc.eop.as_array()[3:])) <= 2.0)
        assert np.all(np.abs(e.centre - sc.eop.centre) <= 1.0)
    with pytest.raises(InputError, match="unknown pose kind"):
        poses.pose("spiral", sc, 0, 1, 0)
