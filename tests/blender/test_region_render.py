"""The region path (``dltlab.check.regions``, ``blender.render.render_regions``): the
composite of the rendered regions is the whole-frame render byte for byte, on a disc
field, an occluded ArUco field with adaptive sampling, and a distorted (OSL) camera, also
behind a thin lens (camera.aperture); and the coarse pass finds an emitter no target declares."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from dltlab import scene_file
from dltlab.check import regions

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"

pytestmark = pytest.mark.blender


def _discs():
    return json.loads(SMALL.read_text())


def _aruco():
    """The occluded-markers field at a third of its resolution, with the default
    (adaptive) sampling: markers that hide one another, regions that merge."""
    d = json.loads((ROOT / "scenes" / "occluded-markers.json").read_text())
    c = d["camera"]
    c.update(width_px=c["width_px"] // 3, height_px=c["height_px"] // 3, pixel_pitch_mm=3 * c["pixel_pitch_mm"])
    return d


def _distorted():
    d = _discs()
    d["camera"]["distortion"] = {"k1": -0.12, "k2": 0.03, "p1": 0.0004}
    d["camera"]["alpha_rad"] = 0.002
    return d


def _defocused():
    """The distorted OSL camera behind a thin lens (camera.aperture): f/0.25 focused at 5 m
    blurs the discs 49-61 m deep into circles 9.9-10.6 px across, which the boxes must hold
    (unlike the 3 px margin alone: without the blur the composite differs)."""
    d = _distorted()
    d["camera"]["aperture"] = {"f_number": 0.25, "focus_distance": 5.0}
    return d


@pytest.mark.parametrize("make,overhead", [(_discs, regions.OVERHEAD_PX), (_aruco, regions.OVERHEAD_PX),
                                           (_aruco, 0), (_distorted, regions.OVERHEAD_PX),
                                           (_defocused, regions.OVERHEAD_PX)],
                         ids=["discs", "aruco-adaptive", "aruco-adaptive-unmerged", "distorted-osl",
                              "defocused-osl"])
def test_the_regions_composite_is_the_whole_frame_byte_for_byte(make, overhead, tmp_path):
    """With no merging (overhead 0) the occluded markers' groups are rendered apart, in
    regions that overlap and whose borders cross other groups' markers: the composite
    takes each group's boxes from its own region, and is still the whole frame."""
    from dltlab.blender import build, camera, render

    sc = scene_file.validate(make(), make.__name__)
    bscene, cam = build.fresh_scene(sc)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    plan = regions.plan(regions.target_boxes(sc, iop, eop, camera.read_distortion(cam)), overhead_px=overhead)
    if overhead == 0:
        r = plan.regions
        assert len(plan) > 10 and any(regions._overlap(r[i], r[j]) for i in range(len(r)) for j in range(i))
    assert 0 < regions.share(plan, sc.width_px, sc.height_px) < 1
    render.render_still(bscene, tmp_path / "full.png")
    frame, _ = render.render_regions(bscene, plan, tmp_path)
    render.write_png(tmp_path / "regions.png", frame)
    full = cv2.imread(str(tmp_path / "full.png"), cv2.IMREAD_UNCHANGED)
    comp = cv2.imread(str(tmp_path / "regions.png"), cv2.IMREAD_UNCHANGED)
    assert full.dtype == comp.dtype == np.uint16 and full.shape == comp.shape == (sc.height_px, sc.width_px)
    for x0, y0, x1, y1 in plan.boxes:                # inside every target's box, byte for byte ...
        assert np.array_equal(full[y0:y1, x0:x1], comp[y0:y1, x0:x1]), (x0, y0, x1, y1)
    assert np.array_equal(full, comp)                # ... and the rest is the black world in both
    assert full.max() > 60000                        # something was rendered
    assert not bscene.render.use_border              # the scene is left as it was


def test_the_coarse_pass_finds_an_emitter_no_target_declares(tmp_path):
    """A copy of a disc placed where no target is: it lies outside every region, and the
    coarse pass puts it within a coarse pixel of its true image."""
    from dltlab.blender import build, camera, render
    from dltlab.core.frames import project_to_pixels

    sc = scene_file.validate(_discs(), "small discs")
    bscene, cam = build.fresh_scene(sc)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    plan = regions.plan(regions.target_boxes(sc, iop, eop))
    clean, _ = render.render_coarse(bscene, tmp_path, regions.COARSE_PERCENT, regions.COARSE_SAMPLES)
    assert len(regions.escaped(clean, plan, sc.width_px, sc.height_px)) == 0
    _stray_disc(bscene, sc)
    X = 0.5 * (sc.points[0] + sc.points[1])
    uv = project_to_pixels(X[None], iop, eop, sc.width_px, sc.height_px, sc.pitch_mm).uv[0]
    inside = [(x0 <= uv[0] < x1 and y0 <= uv[1] < y1) for x0, y0, x1, y1 in plan.regions]
    assert not any(inside)
    img, _ = render.render_coarse(bscene, tmp_path, regions.COARSE_PERCENT, regions.COARSE_SAMPLES)
    esc = regions.escaped(img, plan, sc.width_px, sc.height_px)
    assert len(esc) and np.linalg.norm(esc - uv, axis=1).min() < 100 / regions.COARSE_PERCENT


def _stray_disc(bscene, sc):
    """A copy of a disc halfway between the first two targets, where no region is."""
    import bpy

    src = next(o for o in bscene.objects if o.name.startswith("target "))
    stray = src.copy()
    bscene.collection.objects.link(stray)
    stray.location = (0.5 * (sc.points[0] + sc.points[1]) - sc.origin).tolist()
    bpy.context.view_layer.update()


def test_the_check_on_the_region_path_is_the_whole_frame_check(tmp_path):
    """run_check's default path (regions) against --full-frame on the same scene: the same
    residuals to the last digit, the path and its regions in the report."""
    from dltlab.check import loop

    sc = scene_file.validate(_distorted(), "distorted")
    reg = loop.run_check(scene_obj=sc, out_dir=tmp_path / "r", progress=False)
    whole = loop.run_check(scene_obj=sc, out_dir=tmp_path / "w", progress=False, full_frame=True)
    assert reg["pass"] and whole["pass"]
    assert reg["residuals"] == whole["residuals"] and reg["parameters"] == whole["parameters"]
    p = reg["render_path"]
    assert p["path"] == "regions" and whole["render_path"] == {"path": "full frame"}
    assert p["regions"]["count"] >= 1 and 0 < p["regions"]["share"] < 0.5
    assert p["coarse_pass"]["escaped_pixels"] == 0
    a = cv2.imread(str(tmp_path / "r" / "render.png"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(a, cv2.imread(str(tmp_path / "w" / "render.png"), cv2.IMREAD_UNCHANGED))
    assert "regions" in (tmp_path / "r" / "report.md").read_text()


def test_workbench_renders_the_whole_frame_and_says_why(tmp_path):
    from dltlab.check import loop

    d = _discs()
    d["render"]["engine"] = "BLENDER_WORKBENCH"
    rep = loop.run_check(scene_obj=scene_file.validate(d, "wb"), out_dir=tmp_path, progress=False)
    assert rep["render_path"]["path"] == "full frame"
    assert rep["render_path"]["why"] == regions.whole_frame_reason(scene_file.validate(d, "wb"))
    assert "BLENDER_WORKBENCH renders a whole frame" in rep["render_path"]["why"]
    assert len(rep["residuals"]) >= 6       # it ran through (Workbench is biased: pass or not is its own)


def test_an_emitter_outside_every_region_fails_the_check(tmp_path):
    """What the coarse pass finds fails the check, named in the report, with the overlay."""
    from dltlab.blender import build
    from dltlab.check import loop

    sc = scene_file.validate(_discs(), "small discs")
    bscene, cam = build.fresh_scene(sc)
    _stray_disc(bscene, sc)
    rep = loop.finish(loop.check_steps(sc, bscene, cam, tmp_path, full_frame=False))
    assert not rep["pass"]
    assert rep["render_path"]["coarse_pass"]["escaped_pixels"] > 0
    assert any("outside every rendered region" in f for f in rep["failures"])
    assert (tmp_path / "overlay.png").exists() and (tmp_path / "report.json").exists()


def test_a_footprint_predicted_too_small_renders_the_whole_frame(tmp_path, monkeypatch):
    """Boxes smaller than the targets' images (the margin made negative): the composite is
    lit at the edge of its boxes, and the check renders the whole frame, says why, and passes:
    our misprediction does not fail the user's camera."""
    from dltlab.check import loop

    monkeypatch.setattr(regions, "MARGIN_PX", -2)
    rep = loop.run_check(scene_obj=scene_file.validate(_discs(), "small discs"), out_dir=tmp_path, progress=False)
    assert rep["render_path"] == {"path": "full frame", "why": regions.EDGE_REASON}
    assert rep["pass"]
