"""Dataset exports (pure): the quaternion, and COLMAP's and OpenCV's conventions."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dltlab.core import Eop, Iop
from dltlab.dataset import exports
from dltlab.dataset.truth import check_view, view_truth


def test_quaternion_matches_scipy_for_random_and_half_turn_rotations(rng):
    Rs = list(Rotation.random(200, random_state=1).as_matrix())
    # every branch of Shepperd's method: trace <= 0 with each diagonal element largest
    Rs += [Rotation.from_rotvec(np.pi * np.array(a) / np.linalg.norm(a)).as_matrix()
           for a in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0.2, 0.1, 1], [1, -1, 1])]
    for R in Rs:
        q = exports.quaternion_from_matrix(R)
        x, y, z, w = Rotation.from_matrix(R).as_quat()
        ref = np.array([w, x, y, z]) * (1 if w >= 0 else -1)
        assert q[0] >= 0 and np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
        if abs(q[0]) < 1e-12:              # a half turn: q and -q are the same rotation
            ref = ref * np.sign(ref @ q)
        np.testing.assert_allclose(q, ref, atol=1e-12)


class _Scene:
    """The few fields view_truth reads, for a scene built here."""

    def __init__(self, iop, eop, points):
        self.iop, self.eop, self.points = iop, eop, np.asarray(points, float)
        self.ids = list(range(len(points)))
        self.width_px, self.height_px, self.pitch_mm = 800, 600, 0.01


def _views(alpha=0.0):
    iop = Iop(0.05, -0.03, 8.0, 8.1, alpha)
    pts = [[x, y, z] for x in (-1, 0, 1) for y in (-0.5, 0.5) for z in (0.0, 0.3)] + [[0, 0, 40.0]]  # one behind
    out = []
    for v, kappa in enumerate((0.0, 0.2)):
        eop = Eop(0.1 * v, 0.0, 10.0, 0.01, -0.02, kappa)
        sc = _Scene(iop, eop, pts)
        out.append(view_truth(sc, v, 0, iop, eop, {}))
    return out


def test_view_truth_is_self_consistent_and_flags_points_behind():
    for t in _views():
        assert check_view(json.loads(json.dumps(t))) == []
        assert t["targets"][-1]["u"] is None and not t["targets"][-1]["visible"]
        assert set(t["iop"]) == {"xp_mm", "yp_mm", "cx_mm", "cy_mm", "alpha_rad"}
    bad = _views()[0]
    bad["targets"][0]["u"] += 1e-3
    assert "stored projections disagree" in check_view(bad)[0]


def test_colmap_text_model_puts_the_first_pixel_centre_at_one_half(tmp_path):
    views = _views()
    exports.write_colmap(views, tmp_path / "colmap")
    cams = [ln.split() for ln in (tmp_path / "colmap" / "cameras.txt").read_text().splitlines()
            if not ln.startswith("#")]
    K = np.array(views[0]["opencv"]["K"])
    assert cams[0][1:4] == ["PINHOLE", "800", "600"]
    np.testing.assert_allclose([float(x) for x in cams[0][4:]], [K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5])
    lines = [ln for ln in (tmp_path / "colmap" / "images.txt").read_text().splitlines() if not ln.startswith("#")]
    head, obs = lines[0].split(), lines[1].split()
    q = np.array([float(x) for x in head[1:5]])
    np.testing.assert_allclose(Rotation.from_quat([*q[1:], q[0]]).as_matrix(), views[0]["opencv"]["R"], atol=1e-12)
    first = next(g for g in views[0]["targets"] if g["visible"])
    assert float(obs[0]) == pytest.approx(first["u"] + 0.5) and int(obs[2]) == first["id"] + 1
    assert not (tmp_path / "colmap" / "unrepresentable.txt").exists()
    assert not list((tmp_path / "colmap").glob(".*"))


def test_skewed_views_are_listed_not_approximated(tmp_path):
    exports.write_colmap(_views(alpha=0.002), tmp_path / "colmap")
    text = (tmp_path / "colmap" / "unrepresentable.txt").read_text()
    assert text.count("skew has no COLMAP camera model") == 2 and "alpha_rad=0.002" in text
    assert [ln for ln in (tmp_path / "colmap" / "cameras.txt").read_text().splitlines()
            if not ln.startswith("#")] == []


def test_verify_names_ground_truth_from_before_the_key_rename(tmp_path):
    from dltlab.dataset.manifest import verify

    t = _views()[0]
    t["iop"]["alpha"] = t["iop"].pop("alpha_rad")
    (tmp_path / "views").mkdir()
    (tmp_path / "views" / "000000.json").write_text(json.dumps(t))
    (tmp_path / "manifest.json").write_text(json.dumps({"files": {}, "views": 1}))
    ok, problems = verify(tmp_path)
    assert not ok and problems == ["view 0: ground truth written before the camera keys were renamed "
                                   "(iop.alpha is now iop.alpha_rad); regenerate the dataset"]
