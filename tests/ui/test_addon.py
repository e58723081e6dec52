"""The add-on, headless through the bpy module: registration, properties and the camera
(both directions), each operator's success, poll and error paths, scene-file round
trips. The built extension zip: ``test_extension_zip.py``."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
pytestmark = pytest.mark.blender

from dltlab.blender import camera as blender_camera  # noqa: E402
from dltlab.errors import InputError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"


def _camera(scene):
    cam = blender_camera.new_camera(scene)
    bpy.context.view_layer.objects.active = cam
    return cam


def test_register_adds_one_property_group_per_data_type():
    assert isinstance(bpy.types.Object.bl_rna.properties["dltlab"], bpy.types.PointerProperty)
    assert isinstance(bpy.types.Scene.bl_rna.properties["dltlab"], bpy.types.PointerProperty)
    for op in ("apply_orientation", "read_orientation", "load_scene", "save_scene", "create_targets", "check",
               "show_overlay"):
        assert hasattr(bpy.ops.dltlab, op)
    props = bpy.types.Object.bl_rna.properties["dltlab"].fixed_type.properties
    assert props["omega"].subtype == "ANGLE" and props["cx_mm"].subtype == "DISTANCE_CAMERA"


def test_editing_a_property_updates_the_camera_at_once(scene):
    cam = _camera(scene)
    p = cam.dltlab
    p.width_px, p.height_px, p.pixel_pitch_mm = 1000, 800, 0.01
    p.cx_mm, p.cy_mm, p.xp_mm, p.yp_mm = 30.0, 31.5, 0.2, -0.1
    p.omega, p.phi, p.kappa = math.radians(4), math.radians(-3), math.radians(20)
    p.X0, p.Y0, p.Z0 = 1.0, 2.0, 50.0
    bpy.context.view_layer.update()
    assert cam.rotation_mode == "ZYX"
    np.testing.assert_allclose(tuple(cam.rotation_euler), np.radians([4, -3, 20]), atol=1e-6)
    assert cam.data.type == "PERSP" and cam.data.lens == pytest.approx(30.0)
    # cy > cx: Blender wants both aspects >= 1, so the x aspect carries the ratio
    assert scene.render.pixel_aspect_y == 1.0
    assert scene.render.pixel_aspect_x == pytest.approx(31.5 / 30.0, rel=1e-6)
    iop, eop, model = blender_camera.read_camera(cam, scene, 0.01, np.zeros(3))
    np.testing.assert_allclose(iop.as_array(), [0.2, -0.1, 30.0, 31.5, 0.0], atol=1e-6)
    np.testing.assert_allclose(eop.centre, [1.0, 2.0, 50.0], atol=1e-5)
    p.alpha = 0.002                                    # skew: the custom OSL camera takes over
    assert cam.data.type == "CUSTOM"
    iop, _, model = blender_camera.read_camera(cam, scene, 0.01, np.zeros(3))
    assert model == "custom" and iop.alpha == pytest.approx(0.002, rel=1e-5)


def test_read_orientation_from_a_camera_placed_by_hand(scene):
    cam = _camera(scene)
    cam.dltlab.pixel_pitch_mm = 0.02
    r = scene.render
    r.resolution_x, r.resolution_y = 1200, 900
    cam.data.lens, cam.data.sensor_fit, cam.data.sensor_width = 35.0, "HORIZONTAL", 24.0
    cam.data.shift_x = 0.01
    cam.rotation_mode = "XYZ"
    cam.rotation_euler = (0.2, -0.1, 0.7)
    cam.location = (3.0, -4.0, 20.0)
    bpy.context.view_layer.update()
    assert bpy.ops.dltlab.read_orientation() == {"FINISHED"}
    p = cam.dltlab
    assert (p.width_px, p.height_px) == (1200, 900)
    assert p.cx_mm == pytest.approx(35.0 * 1200 * 0.02 / 24.0, rel=1e-6)
    assert p.xp_mm == pytest.approx(-0.01 * 1200 * 0.02, rel=1e-5)
    assert (p.X0, p.Y0, p.Z0) == pytest.approx((3.0, -4.0, 20.0), abs=1e-5)
    R_hand = np.array(cam.matrix_world)[:3, :3]
    from dltlab.core import rotation_from_opk

    np.testing.assert_allclose(rotation_from_opk(p.omega, p.phi, p.kappa), R_hand, atol=1e-6)
    assert bpy.ops.dltlab.apply_orientation() == {"FINISHED"}   # and back, in omega-phi-kappa form
    assert cam.rotation_mode == "ZYX"
    np.testing.assert_allclose(np.array(cam.matrix_world)[:3, :3], R_hand, atol=1e-6)


def test_camera_operators_poll_needs_an_active_camera(scene):
    assert not bpy.ops.dltlab.apply_orientation.poll()
    assert not bpy.ops.dltlab.read_orientation.poll()
    assert not bpy.ops.dltlab.create_targets.poll()
    assert not bpy.ops.dltlab.save_scene.poll()
    assert not bpy.ops.dltlab.check.poll()
    _camera(scene)
    assert bpy.ops.dltlab.apply_orientation.poll() and bpy.ops.dltlab.read_orientation.poll()
    assert not bpy.ops.dltlab.check.poll()        # no targets yet
    assert not bpy.ops.dltlab.show_overlay.poll()  # no report yet


@pytest.mark.parametrize("path", sorted(p for p in (ROOT / "scenes").glob("*.json") if not p.name.startswith("rig-"))
                         + [SMALL], ids=lambda p: p.name)   # rig-*.json: rig files (``dltlab rig``), not scenes
def test_load_then_save_gives_the_same_scene_file(scene, path, tmp_path):
    assert bpy.ops.dltlab.load_scene(filepath=str(path)) == {"FINISHED"}
    assert bpy.ops.dltlab.save_scene(filepath=str(tmp_path / "saved.json")) == {"FINISHED"}
    assert json.loads((tmp_path / "saved.json").read_text()) == json.loads(path.read_text())
    assert not list(tmp_path.glob(".*"))


def test_load_scene_bad_file_is_reported_and_cancelled(scene, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "x"}))
    with pytest.raises(RuntimeError, match="'camera' is a required property"):
        bpy.ops.dltlab.load_scene(filepath=str(bad))
    with pytest.raises(RuntimeError, match="cannot read scene"):
        bpy.ops.dltlab.load_scene(filepath=str(tmp_path / "missing.json"))


def test_save_scene_without_targets_is_reported(scene, tmp_path):
    _camera(scene)
    with pytest.raises(RuntimeError, match="no targets"):
        bpy.ops.dltlab.save_scene(filepath=str(tmp_path / "s.json"))
    assert not (tmp_path / "s.json").exists()


def test_create_targets_then_check(scene, tmp_path):
    cam = _camera(scene)
    p = cam.dltlab
    p.width_px, p.height_px, p.pixel_pitch_mm = 640, 480, 0.04
    p.cx_mm = p.cy_mm = 24.0
    p.omega, p.phi, p.kappa = math.radians(5), math.radians(-3), math.radians(15)
    p.Z0 = 60.0
    s = scene.dltlab
    s.target_kind, s.target_size, s.generator = "disc", 1.4, "GRID"
    s.columns, s.rows, s.levels, s.near, s.far = 6, 4, 3, 50.0, 60.0
    assert bpy.ops.dltlab.create_targets() == {"FINISHED"}
    assert len(scene.collection.children["dltlab targets"].objects) == 24
    s.output_dir = str(tmp_path / "report")
    assert bpy.ops.dltlab.check() == {"FINISHED"}
    rep = json.loads(s.report_json)
    assert rep["pass"], rep["failures"]
    assert (tmp_path / "report" / "report.json").exists() and bpy.ops.dltlab.show_overlay.poll()
    assert bpy.ops.dltlab.show_overlay() == {"FINISHED"}     # no window here: the image is loaded
    assert any(Path(bpy.path.abspath(im.filepath)).name == "overlay.png" for im in bpy.data.images)
    s.near, s.far = 60.0, 50.0
    with pytest.raises(RuntimeError, match="farthest level"):
        bpy.ops.dltlab.create_targets()


def test_create_targets_from_a_scene_file(scene):
    cam = _camera(scene)
    d = json.loads(SMALL.read_text())
    from dltlab import scene_file as scene_mod
    from dltlab.ui.properties import set_props

    set_props(cam, scene_mod.validate(d, "small"))
    assert bpy.ops.dltlab.create_targets(filepath=str(SMALL)) == {"FINISHED"}
    objs = scene.collection.children["dltlab targets"].objects
    assert sorted(o["dltlab_id"] for o in objs) == [p["id"] for p in d["targets"]["points"]]
    with pytest.raises(RuntimeError, match="cannot read scene"):
        bpy.ops.dltlab.create_targets(filepath=str(SMALL.with_name("nope.json")))


def test_cancelling_a_check_mid_way_leaves_nothing(scene, tmp_path):
    """What Esc does in the modal operator: close the check's generator between stages."""
    from dltlab.blender import scene_io
    from dltlab.check import loop

    assert bpy.ops.dltlab.load_scene(filepath=str(SMALL)) == {"FINISHED"}
    sc = scene_io.current_scene(scene)
    steps = loop.check_steps(sc, scene, scene.camera, tmp_path)
    assert next(steps) == loop.STAGES[0]
    assert next(steps) == loop.STAGES[1]
    next(steps)                                     # the render has been written to staging
    assert list(tmp_path.glob(".dltlab-partial-*/render.png"))
    steps.close()
    assert list(tmp_path.iterdir()) == []


def test_saved_scene_keeps_adaptive_sampling(scene):
    from dltlab.blender import scene_io

    assert bpy.ops.dltlab.load_scene(filepath=str(SMALL)) == {"FINISHED"}
    assert "adaptive_threshold" not in scene_io.scene_dict_from_blender(scene)["render"]
    scene.render.engine = "CYCLES"
    scene.cycles.use_adaptive_sampling = True
    scene.cycles.adaptive_threshold = 0.02
    scene.cycles.adaptive_min_samples = 8
    r = scene_io.scene_dict_from_blender(scene)["render"]
    assert r["min_samples"] == 8 and abs(r["adaptive_threshold"] - 0.02) < 1e-6


def test_a_check_whose_stage_fails_is_reported_as_an_error(scene, tmp_path, monkeypatch):
    """A stage that raises (here the refinement, with the InputError an Iop validation
    would raise inside it) is a failed check with its report kept, reported as an error
    naming the stage, not the scene's bad input."""
    assert bpy.ops.dltlab.load_scene(filepath=str(SMALL)) == {"FINISHED"}

    def fail(*args, **kwargs):
        raise InputError("injected: principal distances must be > 0")
    monkeypatch.setattr("dltlab.check.analysis.refine", fail)
    s = scene.dltlab
    s.output_dir = str(tmp_path / "report")
    with pytest.raises(RuntimeError, match="check failed in the refinement stage: InputError: injected"):
        bpy.ops.dltlab.check()
    rep = json.loads(s.report_json)
    assert rep["pass"] is False and rep["failure"]["stage"] == "refinement"
    assert (tmp_path / "report" / "failure.txt").exists() and bpy.ops.dltlab.show_overlay.poll()


def test_a_saved_scene_keeps_the_camera_and_target_imaging_keys(scene, tmp_path):
    """The sensor, aperture, motion and material of a loaded scene, and its light, are not
    in Blender's camera properties: Save and the Check keep the file's, so the add-on's
    check renders what the file says (and refuses the moving camera, as the command does)."""
    from dltlab.blender import scene_io

    d = json.loads(SMALL.read_text())
    d["camera"]["sensor"] = {"full_well_e": 8000, "read_noise_e": 4, "bit_depth": 12}
    d["camera"]["aperture"] = {"f_number": 4.0, "focus_distance": 50.0}
    d["camera"]["motion"] = {"velocity": [1.0, 0.0, 0.0], "exposure_s": 0.002, "readout_s": 0.01}
    d["targets"]["material"] = "printed"
    d["light"] = {"kind": "area", "seed": 2}
    path = tmp_path / "imaging.json"
    path.write_text(json.dumps(d))
    assert bpy.ops.dltlab.load_scene(filepath=str(path)) == {"FINISHED"}
    back = scene_io.scene_dict_from_blender(scene)
    for k in ("sensor", "aperture", "motion"):
        assert back["camera"][k] == d["camera"][k]
    assert back["targets"]["material"] == "printed" and back["light"] == d["light"]
    with pytest.raises(RuntimeError, match="camera.motion"):
        bpy.ops.dltlab.check()
