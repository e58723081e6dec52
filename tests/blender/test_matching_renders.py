"""Correspondence on rendered fields: a rough approximate camera, close pairs, and a
check that cannot match its targets failing with a report that shows why."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dltlab import fields
from dltlab.core import Eop, Iop

pytestmark = pytest.mark.blender
DLTLAB = str(Path(sys.executable).with_name("dltlab"))


def _field(seed, approx_angle, approx_pos_fraction, focal_fraction, close_pairs=2):
    """A miniature of the field users build: about 60 discs on three levels, a skewed
    camera with cx != cy, a few pairs of discs about 2 diameters apart."""
    rng = np.random.default_rng(seed)
    W, H, pitch = 800, 600, 0.02
    cam = {"xp_mm": 0.2, "yp_mm": -0.1, "cx_mm": 16.0, "cy_mm": 16.16, "alpha_rad": 0.002, "X0": 0.0, "Y0": -20.0,
           "Z0": 40.0, "omega_deg": 26.0, "phi_deg": -3.0, "kappa_deg": float(rng.uniform(-40, 40)),
           "width_px": W, "height_px": H, "pixel_pitch_mm": pitch}
    iop = Iop(cam["xp_mm"], cam["yp_mm"], cam["cx_mm"], cam["cy_mm"], cam["alpha_rad"])
    eop = Eop.from_degrees(cam["X0"], cam["Y0"], cam["Z0"], cam["omega_deg"], cam["phi_deg"], cam["kappa_deg"])
    uv = fields.grid_px(10, 7, (60, 50), (75, 78), (12, 12), rng)
    for k in rng.choice(len(uv) - 1, close_pairs, replace=False):
        uv[k + 1] = uv[k] + [26.0, 2.0]          # disc images about 9 px across: 2.9 diameters apart
    X = fields.back_project(uv, np.array([0.0, 2.0, 4.0])[fields.checker(7, 10, 3)], iop, eop, W, H, pitch)
    dist = float(np.linalg.norm(eop.centre - X.mean(0)))
    return {"name": f"rough-{seed}", "camera": cam,
            "targets": {"kind": "disc", "size": 0.45, "normal": [0, 0, 1], "points": fields.points_json(X, 1)},
            "render": {"engine": "CYCLES", "samples": 16, "seed": 0},
            "approximate": {"angle_deg": approx_angle, "position": approx_pos_fraction * dist,
                            "focal_fraction": focal_fraction, "seed": seed}}


def _check(tmp_path, data):
    f = tmp_path / "scene.json"
    f.write_text(json.dumps(data))
    p = subprocess.run([DLTLAB, "check", "--scene", str(f), "--out", str(tmp_path / "out"), "--json"],
                       capture_output=True, text=True, timeout=300)
    return p, (json.loads(p.stdout) if p.stdout.strip() else None)


@pytest.mark.parametrize("seed", [1, 2])
def test_rough_approximation_and_close_pairs_match_every_target(tmp_path, seed):
    """At the tolerance's edge (3 deg, 5 % of the distance, 2 % in c) every target is
    matched to its own disc, and the check passes."""
    p, rep = _check(tmp_path, _field(seed, 3.0, 0.05, 0.02))
    assert p.returncode == 0, (p.stderr[-2000:], rep and rep["failures"])
    t = rep["targets"]
    assert t["missing"] == [] and t["ambiguous"] == [] and t["duplicated"] == []
    assert t["detected"] + len(t["excluded"]) == t["declared"]    # matched, or excluded with a reason
    assert t["detected"] >= 0.9 * t["declared"]
    assert rep["detection_max_px"] < 0.2                    # no wrong match: they are tens of px off
    assert any("coarse 2-D alignment" in n for n in t["notes"])


def test_a_check_that_cannot_match_fails_with_render_overlay_and_reason(tmp_path):
    """20 degrees off in kappa is beyond any rough camera: nothing can be matched. That is
    a failed check (exit 1) that keeps what explains it, not bad input."""
    p, rep = _check(tmp_path, _field(3, 20.0, 0.0, 0.0))
    assert p.returncode == 1, p.stderr[-2000:]
    assert rep["pass"] is False and "targets matched" in rep["failures"][0]
    out = tmp_path / "out"
    for name in ("render.png", "overlay.png", "report.json", "report.md"):
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "report.json").read_text())["pass"] is False
    assert "Traceback" not in p.stderr
