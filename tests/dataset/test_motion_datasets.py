"""``dltlab dataset`` with a moving camera and a rolling shutter (``camera.motion``): the
view truth (u, v through the shutter, u_global, v_global, t_row), ``verify`` recomputing it,
the rendered detections against it, and the region path's views against whole frames."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

pytestmark = pytest.mark.blender
ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
DLTLAB = str(Path(sys.executable).with_name("dltlab"))
VIEWS = 2


def run(*args, timeout=600):
    return subprocess.run([DLTLAB, "dataset", *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """small-discs (640 x 480, 55 units away) moving sideways at 40 units/s (about 430 px/s in
    the image), rows read over 20 ms, each exposed 2 ms, 32 samples."""
    d = json.loads(SMALL.read_text())
    d["camera"]["motion"] = {"velocity": [40.0, 0.0, 0.0], "exposure_s": 0.002, "readout_s": 0.02}
    d["render"]["samples"] = 32
    path = tmp_path_factory.mktemp("scene") / "moving.json"
    path.write_text(json.dumps(d))
    return path


@pytest.fixture(scope="module")
def moving(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "moving"
    p = run("--scene", scene, "--views", VIEWS, "--out", out, "--seed", 3)
    assert p.returncode == 0, p.stderr[-2000:]
    return out


def _views(folder):
    return [json.loads((folder / "views" / f"{v:06d}.json").read_text()) for v in range(VIEWS)]


def test_the_truth_is_the_rolling_shutter_and_verify_recomputes_it(moving):
    p = run("verify", moving)
    assert p.returncode == 0 and "OK" in p.stdout, p.stdout
    for t in _views(moving):
        assert t["motion"]["readout_s"] == 0.02 and t["motion"]["shutter_s"] == pytest.approx(0.022)
        seen = [g for g in t["targets"] if g["u"] is not None]
        assert len(seen) >= 20
        shift = np.array([[g["u"] - g["u_global"], g["v"] - g["v_global"]] for g in seen])
        assert np.abs(shift).max() > 1.0                    # the shutter moved them by pixels
        assert all(abs(g["t_row"]) <= 0.011 for g in seen)


def test_the_detections_are_at_the_rolling_shutter_truth(moving):
    for t in _views(moving):
        det = json.loads((moving / "views" / f"{t['view']:06d}.det.json").read_text())["detections"]
        g = {x["id"]: x for x in t["targets"]}
        rs = np.array([[d["u"] - g[d["id"]]["u"], d["v"] - g[d["id"]]["v"]] for d in det])
        mid = np.array([[d["u"] - g[d["id"]]["u_global"], d["v"] - g[d["id"]]["v_global"]] for d in det])
        assert len(rs) >= 20
        assert np.sqrt((rs ** 2).sum(1).mean()) < 0.1 and np.sqrt((mid ** 2).sum(1).mean()) > 1.0


def test_verify_finds_a_tampered_rolling_shutter_truth(moving, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(moving, bad)
    f = bad / "views" / "000000.json"
    t = json.loads(f.read_text())
    g = next(x for x in t["targets"] if x["u"] is not None)
    g["u"] += 0.01
    f.write_text(json.dumps(t, indent=1, sort_keys=True))
    p = run("verify", bad)
    assert p.returncode == 1 and "rolling-shutter truth disagrees" in p.stdout


def test_moving_views_by_regions_are_the_whole_frames(scene, moving, tmp_path):
    whole = tmp_path / "whole"
    p = run("--scene", scene, "--views", VIEWS, "--out", whole, "--seed", 3, "--full-frame")
    assert p.returncode == 0, p.stderr[-2000:]
    for v in range(VIEWS):
        a = cv2.imread(str(moving / "views" / f"{v:06d}.png"), cv2.IMREAD_UNCHANGED)
        b = cv2.imread(str(whole / "views" / f"{v:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert np.array_equal(a, b) and a.max() > 60000
        assert (moving / "views" / f"{v:06d}.json").read_bytes() == (whole / "views" / f"{v:06d}.json").read_bytes()


def test_verify_ties_the_motion_record_to_the_datasets_scene(moving, tmp_path):
    """A view whose motion record (and the truth recomputed from it) is not the scene's: the
    recomputation agrees with itself, the comparison with dataset.json does not."""
    import shutil

    from dltlab import motion as M
    from dltlab.dataset.truth import motion_record

    bad = tmp_path / "bad"
    shutil.copytree(moving, bad)
    f = bad / "views" / "000001.json"
    t = json.loads(f.read_text())
    t["motion"] = motion_record(M.Motion(np.array([0.0, 0.0, 0.0]), np.zeros(3), 0.002, 0.02))
    for g in t["targets"]:
        if g["u"] is not None:
            g["u"], g["v"] = g["u_global"], g["v_global"]      # a still camera's truth
    f.write_text(json.dumps(t, indent=1, sort_keys=True))
    p = run("verify", bad)
    assert p.returncode == 1 and "view 1: its motion record differs from the one the dataset's scene gives" in p.stdout
