"""Blender through the bpy module: camera placement and read-back, native against custom
camera, rendered detection against known truth, the whole loop end to end."""

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import random_camera

from dltlab import scene_file as scene_mod
from dltlab.core import Eop, Iop, project
from dltlab.core.frames import comparator_to_pixel

bpy = pytest.importorskip("bpy")
pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
F32 = 2.0 ** -23


def _fresh_scene():
    from dltlab.blender import camera
    from dltlab.blender.render import stdout_to_stderr

    with stdout_to_stderr():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    return scene, camera.new_camera(scene)


def test_native_camera_agrees_with_world_to_camera_view():
    """Blender's own projection against core's, for random cameras with cx != cy and a
    principal point offset. Blender computes in float32 (mathutils), so the bound is a
    few float32 ulps of the pixel coordinate; a wrong sign or aspect is off by pixels."""
    from dltlab.blender import camera as bc

    rng = np.random.default_rng(3)
    scene, cam = _fresh_scene()
    for _ in range(25):
        iop, eop, X = random_camera(rng, alpha=False)
        W, H = int(rng.integers(400, 3000)), int(rng.integers(400, 3000))
        pitch = iop.cx / rng.uniform(800, 3000)
        origin = eop.centre.round(0)
        assert bc.place(cam, scene, iop, eop, W, H, pitch, origin) == "native"
        bpy.context.view_layer.update()
        bc.clip_to(cam, X - origin)
        uv_blender = bc.world_to_camera_view_px(scene, cam, X - origin)
        iop_b, eop_b, model = bc.read_camera(cam, scene, pitch, origin)
        assert model == "native"
        uv_core = comparator_to_pixel(project(X, iop_b, eop_b).xy, W, H, pitch)
        assert np.abs(uv_blender - uv_core).max() <= 16 * F32 * max(W, H)
        # read-back is the declared camera up to Blender's float32 storage
        np.testing.assert_allclose(iop_b.as_array()[:4], iop.as_array()[:4], rtol=1e-6, atol=1e-6 * iop.cx)
        np.testing.assert_allclose(eop_b.centre, eop.centre, atol=1e-6 * np.abs(eop.centre).max() + 1e-5)
        np.testing.assert_allclose(eop_b.R_image_to_ground, eop.R_image_to_ground, atol=1e-6)


@pytest.mark.parametrize("fit", ["AUTO", "VERTICAL", "HORIZONTAL"])
def test_read_back_handles_every_sensor_fit(fit):
    """A camera placed by hand with any sensor_fit reads back as what Blender projects."""
    from dltlab.blender import camera as bc

    scene, cam = _fresh_scene()
    r = scene.render
    r.resolution_x, r.resolution_y = 1200, 1600
    r.pixel_aspect_x, r.pixel_aspect_y = 1.0, 1.1
    cam.data.sensor_fit, cam.data.sensor_width, cam.data.sensor_height = fit, 30.0, 20.0
    cam.data.lens, cam.data.shift_x, cam.data.shift_y = 42.0, 0.03, -0.05
    cam.rotation_mode = "XYZ"
    cam.rotation_euler = (0.3, -0.2, 0.9)
    cam.location = (1.0, -2.0, 40.0)
    bpy.context.view_layer.update()
    rng = np.random.default_rng(0)
    M = np.array(cam.matrix_world)
    v = np.column_stack([rng.uniform(-4, 4, 30), rng.uniform(-4, 4, 30), -rng.uniform(20, 40, 30)])
    X = v @ M[:3, :3].T + M[:3, 3]
    bc.clip_to(cam, X)
    pitch = 0.01
    iop, eop, _ = bc.read_camera(cam, scene, pitch, np.zeros(3))
    uv_core = comparator_to_pixel(project(X, iop, eop).xy, 1200, 1600, pitch)
    uv_blender = bc.world_to_camera_view_px(scene, cam, X)
    assert np.abs(uv_blender - uv_core).max() <= 16 * F32 * 1600


def _small_scene(**camera):
    data = json.loads(SMALL.read_text())
    data["camera"].update(camera)
    return data


def test_native_and_custom_camera_render_the_same_image(tmp_path):
    """alpha = 0: both paths apply. The same scene through Blender's camera and through the
    OSL camera gives the same target positions."""
    from dltlab.blender import build, camera, render
    from dltlab.check.observe import detect_targets
    from dltlab.detect import read_image

    results = {}
    for model in ("native", "custom"):
        sc = scene_mod.validate(_small_scene(model=model), model)
        bscene, cam = build.fresh_scene(sc)
        iop, eop, got = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
        assert got == model
        render.render_still(bscene, tmp_path / f"{model}.png")
        img = read_image(tmp_path / f"{model}.png")
        results[model] = (img, detect_targets(sc, img)[0], iop, eop)
    (img_n, det_n, iop_n, _), (img_c, det_c, iop_c, _) = results["native"], results["custom"]
    np.testing.assert_allclose(iop_c.as_array(), iop_n.as_array(), rtol=1e-6, atol=1e-7)
    assert det_n.ids == det_c.ids and len(det_n.ids) == 24
    diff = det_n.uv - det_c.uv
    assert np.sqrt((diff ** 2).sum(1).mean()) < 0.02
    assert np.abs(img_n - img_c).mean() < 2e-3


def test_end_to_end_small_scene(tmp_path):
    from dltlab.check import loop

    rep = loop.run_check(SMALL, tmp_path, progress=False)
    assert rep["pass"], rep["failures"]
    assert rep["camera_model"] == "native"
    assert rep["targets"] == {**rep["targets"], "declared": 24, "detected": 24, "used": 24}
    assert rep["detection_rms_px"] < 0.05
    for name in ("render.png", "overlay.png", "projection.png", "report.json", "report.md", "report.html"):
        assert (tmp_path / name).stat().st_size > 0
    assert not list(tmp_path.glob(".dltlab-partial-*"))
    saved = json.loads((tmp_path / "report.json").read_text())
    assert set(saved["parameters"]) == {"xp_mm", "yp_mm", "cx_mm", "cy_mm", "alpha_rad", "X0", "Y0", "Z0",
                                        "omega_deg", "phi_deg", "kappa_deg"}
    for row in saved["parameters"].values():
        assert {"truth", "recovered", "error", "sigma"} <= set(row) and row["sigma"] > 0
        assert abs(row["error"]) <= 4 * row["sigma"]


def test_skewed_camera_end_to_end_with_the_osl_camera(tmp_path):
    from dltlab.check import loop

    data = _small_scene(alpha_rad=0.003)
    rep = loop.run_check(None, tmp_path, progress=False, scene_obj=scene_mod.validate(data, "skew"))
    assert rep["camera_model"] == "custom"
    assert rep["pass"], rep["failures"]
    a = rep["parameters"]["alpha_rad"]
    assert a["truth"] == pytest.approx(0.003, rel=1e-5)
    assert abs(a["error"]) < 4 * a["sigma"] < 0.003


@pytest.mark.parametrize("name", ["seed-exp1.json", "skew-camera.json", "distorted-field.json"])
def test_noise_free_loop_recovers_every_parameter_exactly(name, tmp_path):
    from dltlab.check import loop

    rep = loop.run_check(ROOT / "scenes" / name, tmp_path, noise_free=True, progress=False)
    for k, row in rep["parameters"].items():
        scale = max(1.0, abs(row["truth"]))
        assert abs(row["error"]) <= 1e-9 * scale, (k, row)


def test_aruco_targets_detected_against_known_truth(tmp_path):
    """A small coded-target field: every marker found by id, centres within 0.05 px.
    (Ids 30..41: in this layout OpenCV 4.11's ArucoDetector never proposes the outer
    contour of marker 21 in the bottom-right cell.)"""
    from dltlab import fields
    from dltlab.check import loop

    iop, eop = Iop(0.01, -0.02, 6.0, 6.0), Eop.from_degrees(0.0, 0.0, 2.0, 3.0, -2.0, 10.0)
    uv = fields.grid_px(4, 3, (100, 90), (140, 140), (5, 5), np.random.default_rng(2))
    levels = np.array([0.0, 0.2, 0.4])[fields.checker(3, 4, 3)]
    pts = fields.points_json(fields.back_project(uv, levels, iop, eop, 640, 480, 0.01), first_id=30)
    data = {"name": "aruco-small",
            "camera": {"xp_mm": 0.01, "yp_mm": -0.02, "cx_mm": 6.0, "cy_mm": 6.0, "alpha_rad": 0.0, "X0": 0.0,
                       "Y0": 0.0, "Z0": 2.0, "omega_deg": 3.0, "phi_deg": -2.0, "kappa_deg": 10.0,
                       "width_px": 640, "height_px": 480, "pixel_pitch_mm": 0.01},
            "targets": {"kind": "aruco", "size": 0.22, "points": pts},
            "render": {"engine": "CYCLES", "samples": 16, "seed": 0}}
    rep = loop.run_check(None, tmp_path, progress=False, scene_obj=scene_mod.validate(data, "aruco"))
    assert rep["targets"]["detected"] == 12 and rep["targets"]["missing"] == []
    assert rep["detection_rms_px"] < 0.05


def test_distortion_is_read_back_from_the_osl_camera():
    """The coefficients Blender renders with are the scene's, to float32."""
    from dltlab.blender import build, camera

    sc = scene_mod.load(ROOT / "scenes" / "distorted-field.json")
    _, cam = build.fresh_scene(sc)
    d = camera.read_distortion(cam)
    assert np.allclose(d.as_array(), sc.dist.as_array(), rtol=F32, atol=0)


def test_distorted_camera_end_to_end(tmp_path):
    """A wide-angle lens, k1 = -0.3 with k2, p1, p2 and k3 (the corners of the 640 x 480
    frame move by tens of pixels): the loop detects against the true *distorted*
    projection and recovers every parameter, the five coefficients included, within the
    4-sigma rule, at 16 samples."""
    from dltlab import fields
    from dltlab.check import loop
    from dltlab.core import Distortion
    from dltlab.core.distortion import remove_distortion

    dist = {"k1": -0.3, "k2": 0.09, "p1": 0.001, "p2": -0.0006, "k3": -0.012}
    cam = {"xp_mm": 0.03, "yp_mm": -0.02, "cx_mm": 4.5, "cy_mm": 4.509, "alpha_rad": 0.0, "X0": 0.05,
           "Y0": -0.05, "Z0": 2.0, "omega_deg": 4.0, "phi_deg": -3.0, "kappa_deg": 12.0,
           "width_px": 640, "height_px": 480, "pixel_pitch_mm": 0.01, "distortion": dist}
    iop = Iop(cam["xp_mm"], cam["yp_mm"], cam["cx_mm"], cam["cy_mm"])
    eop = Eop.from_degrees(cam["X0"], cam["Y0"], cam["Z0"], cam["omega_deg"], cam["phi_deg"], cam["kappa_deg"])
    corner = np.array([[319.5 * 0.01, 239.5 * 0.01]])
    assert np.linalg.norm(remove_distortion(corner, iop, Distortion(**dist)) - corner) / 0.01 > 20
    uv = fields.grid_px(8, 6, (40, 40), (80, 80), (8, 8), np.random.default_rng(4))
    levels = np.array([0.0, 0.15, 0.3])[fields.checker(6, 8, 3)]
    XYZ = fields.back_project(uv, levels, iop, eop, 640, 480, 0.01, dist=Distortion(**dist))
    data = {"name": "distorted-small", "camera": cam,
            "targets": {"kind": "disc", "size": 0.05, "normal": "camera", "points": fields.points_json(XYZ, 1)},
            "render": {"engine": "CYCLES", "samples": 16, "seed": 0}}
    rep = loop.run_check(None, tmp_path, progress=False, scene_obj=scene_mod.validate(data, "distorted"))
    assert rep["camera_model"] == "custom"
    assert rep["pass"], rep["failures"]
    assert rep["detection_rms_px"] <= 0.03
    assert {"k1", "k2", "p1", "p2", "k3"} <= set(rep["parameters"])
    k1 = rep["parameters"]["k1"]
    assert k1["truth"] == pytest.approx(-0.3, rel=F32) and abs(k1["error"]) <= 4 * k1["sigma"]
    assert rep["targets"]["used"] == rep["targets"]["declared"] == 48


def test_declared_undistortion_for_charuco_consistency():
    """A distorted ChArUco scene's board-consistency test undistorts the refined corners with
    the declared lens (never the truth): a true distorted projection maps back to the
    undistorted one; without distortion there is nothing to do."""
    from dltlab.check import observe
    from dltlab.core.frames import project_to_pixels

    data = json.loads((ROOT / "scenes" / "charuco-pair.json").read_text())
    assert observe._declared_undistortion(scene_mod.validate(data, "pair")) is None
    data["camera"]["distortion"] = {"k1": -0.15, "k2": 0.03, "p1": 0.0005}
    sc = scene_mod.validate(data, "distorted pair")
    und = observe._declared_undistortion(sc)
    distorted = project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist).uv
    plain = project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm).uv
    assert np.abs(distorted - plain).max() > 1.0
    assert np.abs(und(distorted) - plain).max() < 1e-9


def _small_distorted(dist, extra_points=()):
    data = json.loads(SMALL.read_text())
    data["camera"].update(width_px=320, height_px=240, pixel_pitch_mm=0.08, distortion=dist)
    data["render"] = {"engine": "CYCLES", "samples": 8, "seed": 0}
    data["targets"]["points"] += list(extra_points)
    return data


def test_a_target_beyond_the_lens_fold_is_not_imaged(tmp_path):
    """k1 = -0.31 turns the image radius back outside the frame (the scene is valid), and a
    target out there has no image: the check lists it as not imaged, rendered or
    noise-free, instead of failing on its NaN projection."""
    from dltlab.check import loop

    data = _small_distorted({"k1": -0.31}, [{"id": 99, "X": 100.0, "Y": 0.0, "Z": 0.0}])
    sc = scene_mod.validate(data, "beyond the fold")
    rep = loop.run_check(None, tmp_path / "r", progress=False, scene_obj=sc)
    assert rep["pass"], rep["failures"]
    why = "not imaged (behind the camera, or beyond the lens's fold)"
    assert {"id": 99, "status": "excluded", "reason": why} in rep["targets"]["excluded"]
    rep = loop.run_check(None, tmp_path / "n", noise_free=True, progress=False, scene_obj=sc)
    assert rep["pass"] and rep["targets"]["missing"] == []
    assert {"id": 99, "status": "excluded", "reason": why} in rep["targets"]["excluded"]


def test_a_rational_lens_is_checked_with_k4_k5_k6_held(tmp_path):
    """k4..k6 are held at the declared values (the refinement frees k1, k2, p1, p2, k3):
    the noise-free loop is exact."""
    from dltlab.check import loop

    sc = scene_mod.validate(_small_distorted({"k1": -0.1, "k2": 0.02, "p1": 0.001, "k4": 0.05}), "rational")
    rep = loop.run_check(None, tmp_path, noise_free=True, progress=False, scene_obj=sc)
    assert rep["pass"], rep["failures"]
    assert "k4, k5, k6 held" in rep["dlt"]["note"]
    for k, row in rep["parameters"].items():
        assert abs(row["error"]) <= 1e-9 * max(1.0, abs(row["truth"])), (k, row)
