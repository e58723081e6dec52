"""A camera moving through its exposure, with Cycles' rolling shutter (``dltlab.motion``,
``blender.camera.motion``): real renders of a small disc field against the model's truth;
the region path under motion; the check's refusal."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from dltlab import motion as M
from dltlab import scene_file

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))

pytestmark = pytest.mark.blender


def _scene(velocity, readout_s, exposure_s=0.002, angular_deg_s=(0.0, 0.0, 0.0)):
    d = json.loads(SMALL.read_text())
    d["camera"]["motion"] = {"velocity": velocity, "angular_velocity_deg_s": list(angular_deg_s),
                             "exposure_s": exposure_s, "readout_s": readout_s}
    d["render"]["samples"] = 64
    return scene_file.validate(d, "moving small discs")


def _detect(sc, tmp_path):
    """(the render's detections (M, 2), their targets' indices, the camera read back, the render)."""
    from dltlab.blender import build, camera, render
    from dltlab.check.observe import detect_targets
    from dltlab.detect import read_image

    bscene, cam = build.fresh_scene(sc)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    png = tmp_path / "render.png"
    render.render_still(bscene, png)
    det, _ = detect_targets(sc, read_image(png))
    index = {i: k for k, i in enumerate(sc.ids)}
    return np.asarray(det.uv), [index[i] for i in det.ids], (iop, eop), (bscene, cam)


def _rms(r):
    return float(np.sqrt((r ** 2).sum(axis=1).mean()))


def test_the_rendered_rolling_shutter_is_the_model(tmp_path):
    """A camera moving sideways at 50 units/s, 55 units from the field (about 540 px/s in the
    image), turning about all three axes (omega, phi, kappa at 20, -15, 30 degrees/s: Cycles
    slerps between its keyframes, which a single axis would not show), rows read over 20 ms,
    each exposed 2 ms: the detections are as far from the rolling-shutter truth as a still
    camera's are from its projection (within 0.005 px RMS), and pixels from the mid-exposure
    projection and from a shutter read bottom to top."""
    still = _scene([0.0, 0.0, 0.0], 0.02)
    D0, k0, (iop0, eop0), _ = _detect(still, tmp_path)
    m0 = M.Motion.from_block(still.motion)
    uv0, _, _ = M.observed(still.points, iop0, eop0, m0, still.width_px, still.height_px, still.pitch_mm)
    base = _rms(D0 - uv0[k0])

    sc = _scene([50.0, 0.0, 0.0], 0.02, angular_deg_s=(20.0, -15.0, 30.0))
    D, k, (iop, eop), _ = _detect(sc, tmp_path)
    assert np.allclose(eop.as_array(), sc.eop.as_array(), atol=1e-6)     # read back: the mid-exposure pose
    m = M.Motion.from_block(sc.motion)
    uv, ug, t_row = M.observed(sc.points, iop, eop, m, sc.width_px, sc.height_px, sc.pitch_mm)
    flipped = M.Motion(m.velocity, m.angular_velocity_rad_s, m.exposure_s, -m.readout_s)   # bottom first
    uv_up, _, _ = M.observed(sc.points, iop, eop, flipped, sc.width_px, sc.height_px, sc.pitch_mm)
    assert len(k) >= 20
    assert _rms(D - uv[k]) <= base + 0.005, (_rms(D - uv[k]), base)
    assert _rms(D - ug[k]) > 1.0 and _rms(D - uv_up[k]) > 1.0
    assert np.nanmax(np.abs(t_row)) <= m.shutter_s / 2


def test_the_region_composite_of_a_moving_camera_is_the_whole_frame(tmp_path):
    """The boxes swept over the shutter (``regions.swept_boxes``) hold each target's trail,
    and Cycles times each row by its place in the whole frame, so the composite is the
    whole-frame render byte for byte."""
    from dltlab.blender import build, camera, render
    from dltlab.check import regions

    sc = _scene([50.0, 0.0, 0.0], 0.02, exposure_s=0.004, angular_deg_s=(0.0, 0.0, 10.0))
    bscene, cam = build.fresh_scene(sc)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    still = regions.target_boxes(sc, iop, eop)
    boxes = regions.swept_boxes(sc, iop, eop, None, M.Motion.from_block(sc.motion))
    assert len(boxes) > 2 * len(still)
    plan = regions.plan(boxes)
    render.render_still(bscene, tmp_path / "full.png")
    frame, _ = render.render_regions(bscene, plan, tmp_path)
    assert np.array_equal(frame, cv2.imread(str(tmp_path / "full.png"), cv2.IMREAD_UNCHANGED))
    assert not regions.touches_edge(frame, plan)
    # the still camera's boxes would cut the trails: the guard sees it
    cut = regions.plan(still)
    frame_cut, _ = render.render_regions(bscene, cut, tmp_path)
    assert regions.touches_edge(frame_cut, cut)


def test_a_still_scene_has_no_motion_blur(tmp_path):
    from dltlab.blender import build

    sc = scene_file.load(SMALL)
    bscene, cam = build.fresh_scene(replace(sc))
    assert not bscene.render.use_motion_blur and cam.animation_data is None


def test_the_check_refuses_a_moving_camera(tmp_path):
    d = json.loads(SMALL.read_text())
    d["camera"]["motion"] = {"velocity": [1.0, 0.0, 0.0], "exposure_s": 0.002, "readout_s": 0.01}
    scene = tmp_path / "moving.json"
    scene.write_text(json.dumps(d))
    p = subprocess.run([DLTLAB, "check", "--scene", str(scene), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert "camera.motion" in p.stderr and "dltlab dataset" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "out" / "report.json").exists()
