"""``dltlab dataset`` with a distorted camera and with --vary-iop: ground truth with the
coefficients, ``verify``, and the exports read back by cv2, pycolmap and the BOP format's
definition (real Blender renders, small: 320x240, 3 views, 8 samples); the region path's
views (``dataset.worker.render_view``) against whole frames."""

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
DIST = {"k1": -0.12, "k2": 0.03, "p1": 0.0008, "p2": -0.0005}
VIEWS = 3


def run(*args, timeout=600):
    return subprocess.run([DLTLAB, "dataset", *map(str, args)], capture_output=True, text=True, timeout=timeout)


def distorted_scene(folder):
    """small-discs at 320x240 (the same field of view), 8 samples, with DIST."""
    s = json.loads(SMALL.read_text())
    s["name"] = "small-discs-distorted"
    s["camera"].update(width_px=320, height_px=240, pixel_pitch_mm=0.08, distortion=DIST)
    s["render"]["samples"] = 8
    path = Path(folder) / "distorted.json"
    path.write_text(json.dumps(s))
    return path


def views(folder):
    return [json.loads((Path(folder) / "views" / f"{v:06d}.json").read_text()) for v in range(VIEWS)]


def visible(t):
    g = [g for g in t["targets"] if g["visible"]]
    return np.array([[x["X"], x["Y"], x["Z"]] for x in g]), np.array([[x["u"], x["v"]] for x in g])


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    return distorted_scene(tmp_path_factory.mktemp("scene"))


@pytest.fixture(scope="module")
def distorted(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("dist") / "ds"
    p = run("--scene", scene, "--views", VIEWS, "--out", out, "--seed", 4)
    assert p.returncode == 0, p.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def varied(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("vary") / "ds"
    p = run("--scene", scene, "--views", VIEWS, "--out", out, "--seed", 4, "--vary-iop")
    assert p.returncode == 0, p.stderr[-2000:]
    (out.parent / "stderr.txt").write_text(p.stderr)
    return out


def test_truth_holds_the_coefficients_and_verify_passes(distorted):
    from dltlab.core.frames import project_to_pixels
    from dltlab.vocabulary import eop_from_values, iop_from_values

    for t in views(distorted):
        assert set(t["distortion"]) == {"k1", "k2", "p1", "p2", "k3"}
        want = [DIST.get(k, 0.0) for k in ("k1", "k2", "p1", "p2", "k3")]
        np.testing.assert_allclose(t["opencv"]["dist"], want, rtol=1e-6)    # Blender stores float32
        assert [t["distortion"][k] for k in ("k1", "k2", "p1", "p2", "k3")] == t["opencv"]["dist"]
        X, uv = visible(t)
        plain = project_to_pixels(X, iop_from_values(t["iop"]), eop_from_values(t["eop"]), 320, 240, 0.08).uv
        assert np.abs(plain - uv).max() > 0.5      # the stored projections are the distorted ones
    p = run("verify", distorted)
    assert p.returncode == 0 and "OK" in p.stdout, p.stdout


def test_opencv_yaml_has_the_coefficients_and_project_points_reproduces_the_truth(distorted):
    import cv2

    for t in views(distorted):
        fs = cv2.FileStorage(str(distorted / "opencv" / f"{t['view']:06d}.yml"), cv2.FILE_STORAGE_READ)
        K, d = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat()
        R, tv = fs.getNode("R").mat(), fs.getNode("t").mat()
        fs.release()
        np.testing.assert_array_equal(d.ravel(), t["opencv"]["dist"])
        X, uv = visible(t)
        got, _ = cv2.projectPoints(X, cv2.Rodrigues(R)[0], tv, K, d)
        assert np.abs(got.reshape(-1, 2) - uv).max() < 1e-6


def test_colmap_has_one_shared_opencv_camera_and_pycolmap_reprojects(distorted):
    pycolmap = pytest.importorskip("pycolmap")
    cams = [ln.split() for ln in (distorted / "colmap" / "cameras.txt").read_text().splitlines()
            if not ln.startswith("#")]
    assert len(cams) == 1 and cams[0][:4] == ["1", "OPENCV", "320", "240"]
    assert _worst_colmap_residual(pycolmap, distorted, {"OPENCV"}, n_cameras=1) < 1e-6


def _worst_colmap_residual(pycolmap, folder, models, n_cameras):
    r = pycolmap.Reconstruction()
    r.read_text(str(folder / "colmap"))
    assert r.num_images() == VIEWS and len(r.cameras) == n_cameras
    worst = 0.0
    for im in r.images.values():
        cam = r.cameras[im.camera_id]
        assert cam.model.name in models
        t = json.loads((folder / "views" / im.name.replace(".png", ".json")).read_text())
        cfw = im.cam_from_world() if callable(im.cam_from_world) else im.cam_from_world
        X, uv = visible(t)
        got = cam.img_from_cam(np.array([cfw * x for x in X]))
        worst = max(worst, np.abs(got - 0.5 - uv).max())
    return worst


def test_bop_scene_camera_is_k_r_t_and_lists_the_distorted_views(distorted):
    from dltlab.dataset.truth import opencv_project

    bop = json.loads((distorted / "bop" / "scene_camera.json").read_text())
    assert sorted(bop) == [str(v) for v in range(VIEWS)]
    for t in views(distorted):
        c = bop[str(t["view"])]
        assert c["depth_scale"] == 1.0
        K, R = np.reshape(c["cam_K"], (3, 3)), np.reshape(c["cam_R_w2c"], (3, 3))
        np.testing.assert_array_equal(K, t["opencv"]["K"])
        np.testing.assert_array_equal(R, t["opencv"]["R"])
        np.testing.assert_array_equal(c["cam_t_w2c"], t["opencv"]["t"])
        X, uv = visible(t)
        # s [u, v, 1]' = K (R X + t): the camera without its distortion
        h = (X @ R.T + c["cam_t_w2c"]) @ K.T
        np.testing.assert_allclose(h[:, :2] / h[:, 2:], opencv_project(X, K, R, c["cam_t_w2c"]), atol=1e-9)
    assert (distorted / "bop" / "distorted.txt").read_text().count("BOP has no distortion") == VIEWS


def test_vary_iop_views_differ_within_their_ranges_and_verify_passes(varied, distorted):
    from dltlab.dataset import intrinsics

    vs = views(varied)
    cfg = json.loads((varied / "dataset.json").read_text())
    assert cfg["vary_iop"] is True
    base = views(distorted)[0]
    iops = [tuple(t["iop"].values()) for t in vs]
    dists = [tuple(t["opencv"]["dist"]) for t in vs]
    assert len(set(iops)) == VIEWS and len(set(dists)) == VIEWS
    for t in vs:
        rel = t["iop"]["cx_mm"] / base["iop"]["cx_mm"] - 1
        assert abs(rel) <= intrinsics.FOCAL_RANGE + 1e-6
        assert t["iop"]["cy_mm"] / base["iop"]["cy_mm"] - 1 == pytest.approx(rel, abs=1e-6)
        assert abs(t["iop"]["xp_mm"] - base["iop"]["xp_mm"]) <= intrinsics.POINT_RANGE * 320 * 0.08 + 1e-6
        assert abs(t["iop"]["yp_mm"] - base["iop"]["yp_mm"]) <= intrinsics.POINT_RANGE * 240 * 0.08 + 1e-6
        for k, v in DIST.items():
            assert abs(t["distortion"][k] / v - 1) <= intrinsics.DIST_RANGE + 1e-6
        assert t["distortion"]["k3"] == 0.0
    p = run("verify", varied)
    assert p.returncode == 0 and "OK" in p.stdout, p.stdout


def test_each_view_is_rendered_with_its_own_iop_and_distortion(varied, distorted):
    """The detections (disc centres, unaware of the lens) lie at the view's distorted true
    projections, not at the undistorted ones: Blender rendered the camera the truth holds."""
    from dltlab.core.frames import project_to_pixels
    from dltlab.vocabulary import eop_from_values, iop_from_values

    for folder in (distorted, varied):
        for t in views(folder):
            det = {d["id"]: (d["u"], d["v"])
                   for d in json.loads((folder / "views" / f"{t['view']:06d}.det.json").read_text())["detections"]}
            g = [g for g in t["targets"] if g["id"] in det]
            assert len(g) >= 20
            D = np.array([det[x["id"]] for x in g])
            T = np.array([[x["u"], x["v"]] for x in g])
            X = np.array([[x["X"], x["Y"], x["Z"]] for x in g])
            plain = project_to_pixels(X, iop_from_values(t["iop"]), eop_from_values(t["eop"]), 320, 240, 0.08).uv
            assert np.abs(D - T).max() < 0.25 and np.abs(D - plain).max() > 1.0


def test_vary_iop_colmap_has_one_camera_per_view_and_reprojects(varied):
    pycolmap = pytest.importorskip("pycolmap")
    assert _worst_colmap_residual(pycolmap, varied, {"OPENCV"}, n_cameras=VIEWS) < 1e-6


def test_vary_iop_is_the_same_for_a_shard(scene, varied, tmp_path):
    p = run("--scene", scene, "--views", VIEWS, "--out", tmp_path / "sh", "--seed", 4, "--vary-iop",
            "--shard", "1/2")
    assert p.returncode == 0, p.stderr[-2000:]
    assert (tmp_path / "sh" / "views" / "000001.json").read_bytes() == \
        (varied / "views" / "000001.json").read_bytes()

def _images(folder):
    return [cv2.imread(str(folder / "views" / f"{v:06d}.png"), cv2.IMREAD_UNCHANGED) for v in range(VIEWS)]


def test_region_views_are_the_whole_frames_pixel_for_pixel(scene, varied, tmp_path):
    whole = tmp_path / "whole"
    p = run("--scene", scene, "--views", VIEWS, "--out", whole, "--seed", 4, "--vary-iop", "--full-frame")
    assert p.returncode == 0, p.stderr[-2000:]
    for a, b in zip(_images(varied), _images(whole)):
        assert a.dtype == b.dtype == np.uint16 and a.shape == b.shape == (240, 320)
        assert np.array_equal(a, b) and a.max() > 60000
    for v in range(VIEWS):     # the truth and the detections, byte for byte
        for suffix in (".json", ".det.json"):
            name = f"{v:06d}{suffix}"
            assert (varied / "views" / name).read_bytes() == (whole / "views" / name).read_bytes(), name
    # the varied views were composites, not whole frames rendered after a failed region render
    assert "reached the edge of its region" not in (varied.parent / "stderr.txt").read_text()


def test_a_region_lit_at_its_edge_renders_the_whole_frame(scene, monkeypatch, tmp_path, capfd):
    """Regions predicted smaller than the targets' images (the margin made negative): the
    composite is lit at a region's edge, and the view is the whole frame all the same."""
    from dltlab.check import regions
    from dltlab.dataset import worker
    from dltlab.scene_file import validate

    cfg = {"scene": json.loads(scene.read_text())}
    job = [(0, validate(cfg["scene"], "s").eop.as_array().tolist(), 0)]
    out = tmp_path / "ds"
    (out / "views").mkdir(parents=True)
    worker.render_views(cfg, out, job, threads=0, full_frame=True)
    whole = cv2.imread(str(out / "views" / "000000.png"), cv2.IMREAD_UNCHANGED)
    monkeypatch.setattr(regions, "MARGIN_PX", -2)
    (out / "views" / "000000.json").unlink()
    worker.render_views(cfg, out, job, threads=0)
    assert regions.EDGE_REASON in capfd.readouterr().err
    assert np.array_equal(cv2.imread(str(out / "views" / "000000.png"), cv2.IMREAD_UNCHANGED), whole)


def test_touches_edge_is_the_region_border_only():
    from dltlab.check.regions import touches_edge

    f = np.zeros((40, 60), np.uint16)
    f[10:20, 10:20] = 65535
    assert not touches_edge(f, [[8, 8, 22, 22]])
    assert touches_edge(f, [[8, 8, 19, 22]])            # the right edge cuts the square
    g = np.zeros((40, 60), np.float32)
    g[0:5, 0:5] = 1.0
    assert not touches_edge(g, [[0, 0, 7, 7]])          # the frame's own edge is no region edge
    g[6, 3] = 2e-3
    assert touches_edge(g, [[0, 0, 7, 7]])
