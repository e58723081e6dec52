"""The moving camera and the rolling shutter (``dltlab.motion``), without Blender: Cycles'
pose interpolation, the row times, and the truth against an independent simulation of
the sensor on seeded fields."""

import json
from pathlib import Path

import numpy as np
import pytest

from dltlab import motion as M
from dltlab import scene_file
from dltlab.core import Eop
from dltlab.core.frames import project_to_pixels

ROOT = Path(__file__).resolve().parents[1]


def _scene():
    return scene_file.load(ROOT / "tests" / "data" / "small-discs.json")


def _simulate(P, iop, motion, eop, W, H, pitch, dist=None, n=400001):
    """The sensor by brute force: the whole shutter sampled uniformly, each sample kept
    where the row the point falls in is open, the linear model's pose (no interpolation:
    exact for a camera that only translates)."""
    h = motion.shutter_s / 2
    t = np.linspace(-h, h, n)
    out = np.full((len(P), 2), np.nan)
    C = np.asarray(eop.centre) + np.outer(t, motion.velocity)
    for i, X in enumerate(P):
        # a translating camera: the point moves by -velocity t relative to it
        Xs = X - (C - np.asarray(eop.centre))
        uv = project_to_pixels(Xs, iop, eop, W, H, pitch, dist).uv
        v = uv[:, 1]
        inside = np.isfinite(v) & (v >= -0.5) & (v < H - 0.5)
        t_open = ((np.where(inside, v, 0.0) + 1) / H - 0.5) * motion.readout_s
        keep = inside & (np.abs(t - t_open) <= motion.exposure_s / 2)
        if keep.any():
            out[i] = uv[keep].mean(axis=0)
    return out


def test_a_still_camera_observes_the_projection():
    sc = _scene()
    m = M.Motion(np.zeros(3), np.zeros(3), 0.004, 0.03)
    uv, ug, t_row = M.observed(sc.points, sc.iop, sc.eop, m, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist)
    assert np.nanmax(np.abs(uv - ug)) < 1e-9
    # each point recorded about the time its row is read
    assert np.allclose(t_row, M.row_time_s(ug[:, 1], sc.height_px, 0.03), atol=2e-6)


@pytest.mark.parametrize("seed", range(4))
def test_the_rolling_shutter_truth_is_the_simulated_sensor(seed):
    """Seeded translating cameras (sideways, up, towards the field; image speeds of tens to
    hundreds of px over the readout): the truth is the brute-force sensor's to 2e-3 px, and
    far from the mid-exposure projection."""
    rng = np.random.default_rng(seed)
    sc = _scene()
    v = rng.normal(0, 30, 3)
    m = M.Motion(v, np.zeros(3), float(rng.uniform(0.001, 0.006)), float(rng.uniform(0.005, 0.03)))
    uv, ug, _ = M.observed(sc.points, sc.iop, sc.eop, m, sc.width_px, sc.height_px, sc.pitch_mm)
    sim = _simulate(sc.points, sc.iop, m, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm)
    ok = np.isfinite(uv[:, 0]) & np.isfinite(sim[:, 0])
    assert ok.sum() >= 20
    assert np.abs(uv[ok] - sim[ok]).max() < 2e-3
    assert np.abs(uv[ok] - ug[ok]).max() > 0.5


def test_a_target_moving_with_the_readout_is_recorded_for_longer():
    """A camera moving so that the image runs down the frame at about the readout's speed
    (a 2 s readout over 480 rows, 240 px/s; the image at 230-241 px/s): a point rides with
    the open rows for over a second, 100 exposures, and the truth is still the simulated
    sensor's (a window of a few exposures about the time its row is read was 136 px off)."""
    sc = _scene()
    m = M.Motion(np.array([0.0, 20.0, 0.0]), np.zeros(3), 0.01, 2.0)
    uv, ug, _ = M.observed(sc.points, sc.iop, sc.eop, m, sc.width_px, sc.height_px, sc.pitch_mm)
    sim = _simulate(sc.points, sc.iop, m, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm, n=2000001)
    ok = np.isfinite(uv[:, 0]) & np.isfinite(sim[:, 0])
    assert ok.sum() >= 4 and np.abs(uv[ok] - sim[ok]).max() < 5e-3


def test_the_pose_is_cycles_interpolation_of_the_three_keyframes():
    e = Eop(1.0, 2.0, 30.0, 0.1, -0.05, 0.3)
    m = M.Motion(np.array([0.5, -0.2, 0.1]), np.radians([30.0, -20.0, 45.0]), 0.01, 0.02)
    keys = m.keyframe_times_s()
    C, R = M.pose_at(m, e, np.array(keys))
    for k, t in enumerate(keys):
        lin = m.linear_pose(e, t)
        assert np.allclose(C[k], lin.centre, atol=1e-12) and np.allclose(R[k], lin.R_image_to_ground, atol=1e-12)
    # between keyframes: the position linear, the rotation within a small angle of the linear model's
    t = np.linspace(-0.015, 0.015, 31)
    C, R = M.pose_at(m, e, t)
    assert np.allclose(C, e.centre + np.outer(t, m.velocity), atol=1e-12)
    for tk, Rk in zip(t, R):
        d = Rk.T @ m.linear_pose(e, tk).R_image_to_ground
        assert np.degrees(np.arccos(np.clip((np.trace(d) - 1) / 2, -1, 1))) < 1e-3
    assert m.shutter_s == pytest.approx(0.03) and m.rolling_shutter_duration == pytest.approx(1 / 3)


def test_a_global_shutter_averages_over_the_exposure():
    """readout 0: every row at t = 0; a sideways camera smears a point symmetrically, so its
    recorded image is the mid-exposure projection to within the perspective's curvature."""
    sc = _scene()
    m = M.Motion(np.array([40.0, 0, 0]), np.zeros(3), 0.005, 0.0)
    uv, ug, t_row = M.observed(sc.points, sc.iop, sc.eop, m, sc.width_px, sc.height_px, sc.pitch_mm)
    ok = np.isfinite(uv[:, 0])
    assert np.abs(uv[ok] - ug[ok]).max() < 5e-3 and np.abs(t_row[ok]).max() < 1e-5


def test_the_scene_file_takes_the_block_with_its_defaults():
    d = json.loads((ROOT / "tests" / "data" / "small-discs.json").read_text())
    d["camera"]["motion"] = {"exposure_s": 0.002}
    m = M.Motion.from_block(scene_file.validate(d, "s").motion)
    assert m.readout_s == 0 and not m.velocity.any() and not m.angular_velocity_rad_s.any()
    d["camera"]["motion"] = {"exposure_s": 0}
    with pytest.raises(Exception, match="exposure_s"):
        scene_file.validate(d, "s")
