"""Scenes without the sensor, aperture, motion and material keys render as they did before
those keys existed, pixel for pixel: the renders of five small scenes (discs, ArUco,
ChArUco, a distorted and a skewed OSL camera) against the pixel hashes the code before
them produced (tests/data/render_hashes.json, made by ``render_hashes`` at commit 83a98a4)."""

import hashlib
import json
from pathlib import Path

import cv2
import pytest

from dltlab import scene_file

ROOT = Path(__file__).resolve().parents[2]
HASHES = ROOT / "tests" / "data" / "render_hashes.json"

pytestmark = pytest.mark.blender


def _small(path, div, samples=16):
    d = json.loads(Path(path).read_text())
    c = d["camera"]
    c.update(width_px=c["width_px"] // div, height_px=c["height_px"] // div, pixel_pitch_mm=div * c["pixel_pitch_mm"])
    d["render"]["samples"] = samples
    return d


CASES = {"small-discs": (ROOT / "tests" / "data" / "small-discs.json", 1),
         "closerange-aruco": (ROOT / "scenes" / "closerange-aruco.json", 4),
         "charuco-pair": (ROOT / "scenes" / "charuco-pair.json", 4),
         "distorted-field": (ROOT / "scenes" / "distorted-field.json", 4),
         "skew-camera": (ROOT / "scenes" / "skew-camera.json", 4)}


def render_hashes(names, folder):
    """{name: "sha256 shape dtype"} of the whole-frame render of each case."""
    from dltlab.blender import build, render

    out = {}
    for name in names:
        path, div = CASES[name]
        sc = scene_file.validate(_small(path, div), name)
        bscene, _ = build.fresh_scene(sc)
        png = Path(folder) / f"{name}.png"
        render.render_still(bscene, png)
        a = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
        out[name] = f"{hashlib.sha256(a.tobytes()).hexdigest()} {a.shape} {a.dtype}"
    return out


def test_scenes_without_the_new_keys_render_as_before(tmp_path):
    want = json.loads(HASHES.read_text())["hashes"]
    assert set(want) == set(CASES)
    assert render_hashes(sorted(CASES), tmp_path) == {k: want[k] for k in sorted(CASES)}
