"""camera.aperture rendered (``dltlab.lens``): Blender's depth of field on the native camera
and the thin lens of our OSL camera (skewed, distorted) blur a disc field as the thin lens
predicts, the detected centres of the defocused discs stay on the truth (the chief ray's
projection), and a camera placed without an aperture renders as before.

The field: tests/data/small-discs.json at a tenth of its size (24 discs of 0.16 m on three
levels, 4.9 to 6.1 m deep, 640 x 480 px, c = 24 mm, 0.04 mm pixels), SAMPLES fixed samples.
The lens: f/0.8 focused at 3 m, so blur circles 2.2 to 3.1 px across (the nearest discs
blurred least; BLUR_RANGE_PX), against discs some 17 px across.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from dltlab import lens, scene_file
from dltlab.core.frames import comparator_to_pixel, project_to_pixels
from dltlab.core.targets import disc_image_centroids

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small-discs.json"
SCALE = 0.1              # of small-discs: the field 5-6 m deep, so a focus at 3 m blurs each depth apart
F_NUMBER, FOCUS_M = 0.8, 3.0
SAMPLES = 128            # the blur's measurement noise: 2.4 % a disc (1.8 % at 256, 4.9 % at 64)
IDENTITY_SAMPLES = 16    # the byte-identity test needs no more
BLUR_RANGE_PX = (2.1, 3.2)   # the blur circles' diameters this lens gives the field (asserted below)
BLUR_MEAN_RTOL = 0.02        # the field's mean measured / predicted blur diameter
BLUR_RTOL = 0.10             # ... and each disc's (the measurement's noise, 4 sigma)
SLOPE_TOL = 0.2              # measured against predicted over the field's depths: slope 1
BIAS_PX = 0.01               # the bound on the field's mean centre error

pytestmark = pytest.mark.blender


def _field(camera="native", aperture=True, samples=SAMPLES):
    d = json.loads(SMALL.read_text())
    c = d["camera"]
    for k in ("X0", "Y0", "Z0"):
        c[k] *= SCALE
    for p in d["targets"]["points"]:
        for k in ("X", "Y", "Z"):
            p[k] *= SCALE
    d["targets"]["size"] *= SCALE
    d["render"]["samples"] = samples
    if camera == "osl":
        c["distortion"] = {"k1": -0.12, "k2": 0.03, "p1": 0.0004}
        c["alpha_rad"] = 0.002
    if aperture:
        c["aperture"] = {"f_number": F_NUMBER, "focus_distance": FOCUS_M}
    return scene_file.validate(d, f"small discs / 10, {camera}{', defocused' if aperture else ''}")


def _render(sc, path):
    """(image, iop, eop, distortion, aperture) read back from the camera Blender rendered."""
    from dltlab.blender import build, camera, render
    from dltlab.detect.image import read_image

    bscene, cam = build.fresh_scene(sc)
    render.render_still(bscene, path)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    return read_image(path), iop, eop, camera.read_distortion(cam), camera.read_aperture(cam)


@pytest.fixture(scope="module", params=["native", "osl"])
def renders(request, tmp_path_factory):
    """The field in focus (no aperture) and defocused, through one camera."""
    tmp = tmp_path_factory.mktemp(f"aperture-{request.param}")
    sharp_sc, blur_sc = _field(request.param, aperture=False), _field(request.param)
    sharp = _render(sharp_sc, tmp / "sharp.png")
    blur = _render(blur_sc, tmp / "blur.png")
    return {"camera": request.param, "sharp_sc": sharp_sc, "blur_sc": blur_sc, "sharp": sharp, "blur": blur}


def _truth(sc, iop, eop, dist):
    """Each disc's image centroid through the chief rays: the pinhole camera's, lens
    distortion included (the ellipse's centre without it)."""
    c = disc_image_centroids(iop, eop, dist, sc.points, sc.target_normals(), sc.target_size / 2)
    return comparator_to_pixel(c, sc.width_px, sc.height_px, sc.pitch_mm)


def _moments(img, box):
    """Intensity-weighted centroid (2,) and covariance (2, 2), px, over ``box``."""
    x0, y0, x1, y1 = box
    w = img[y0:y1, x0:x1].astype(float)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    m = w.sum()
    c = np.array([(w * xx).sum(), (w * yy).sum()]) / m
    dx, dy = xx - c[0], yy - c[1]
    return c, np.array([[(w * dx * dx).sum(), (w * dx * dy).sum()], [(w * dx * dy).sum(), (w * dy * dy).sum()]]) / m


def test_the_camera_reads_back_the_thin_lens(renders):
    """The aperture Cycles renders, read back: the declared f-number and focus (float32), a
    diameter of c / N in metres for both cameras, and none without the key."""
    ap = renders["blur"][4]
    iop = renders["blur"][1]
    assert renders["sharp"][4] is None
    assert ap["f_number"] == pytest.approx(F_NUMBER, rel=1e-7)
    assert ap["focus_distance"] == pytest.approx(FOCUS_M, rel=1e-7)
    assert ap["aperture_diameter"] == pytest.approx(lens.aperture_diameter(F_NUMBER, iop.cx), rel=1e-6)


def test_the_blur_is_the_thin_lens_blur_circle(renders):
    """The defocused image of each disc is its sharp image spread by its blur circle: a
    uniform disc (radius r) adds r^2/4 to the image's variance along each axis, through the
    camera's local scale (cy/cx, skew, distortion), so the trace of (defocused - sharp)
    covariance is the blur circle's. The prediction: the trace of the blur circle's rim
    (``lens.blur_circle_points``) projected through the camera read back, halved."""
    S, iop, eop, dist, _ = renders["sharp"]
    B, _, _, _, ap = renders["blur"]
    sc = renders["blur_sc"]
    boxes = _boxes(sc, iop, eop, dist)
    rim = lens.blur_circle_points(sc.points, eop, ap["aperture_diameter"], ap["focus_distance"], 64)
    uv = project_to_pixels(rim.reshape(-1, 3), iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, dist).uv
    uv = uv.reshape(len(sc.points), 64, 2)
    pred, meas = [], []
    for k, box in enumerate(boxes):
        _, cov_s = _moments(S, box)
        _, cov_b = _moments(B, box)
        meas.append(2 * np.sqrt(2 * np.trace(cov_b - cov_s)))       # diameter of the uniform disc of that variance
        pred.append(2 * np.sqrt(np.trace(np.cov(uv[k].T, bias=True))))
    pred, meas = np.array(pred), np.array(meas)
    ratio = meas / pred
    slope = np.polyfit(pred, meas, 1)[0]
    print(f"\n{renders['camera']}: blur circle diameters {pred.min():.2f}-{pred.max():.2f} px predicted; "
          f"measured / predicted {ratio.mean():.4f} mean, {ratio.min():.4f}-{ratio.max():.4f}, "
          f"std {ratio.std():.4f}; slope over the depths {slope:.3f}")
    assert BLUR_RANGE_PX[0] <= pred.min() and pred.max() <= BLUR_RANGE_PX[1]
    # the depth changes the blur by a third across the field: the formula's 1/s - 1/Z is what is tested
    assert pred.max() / pred.min() > 1.25
    assert abs(ratio.mean() - 1) <= BLUR_MEAN_RTOL
    np.testing.assert_allclose(meas, pred, rtol=BLUR_RTOL)
    assert abs(slope - 1) <= SLOPE_TOL


def _boxes(sc, iop, eop, dist):
    """Each disc's box with its blur (``regions.target_boxes``), 2 px more: the moments
    take in every lit pixel."""
    from dltlab.check import regions

    b = regions.target_boxes(sc, iop, eop, dist) + [-2, -2, 2, 2]
    return np.clip(b, 0, [sc.width_px, sc.height_px] * 2)


def test_a_defocused_discs_detected_centre_is_unbiased(renders):
    """The check's own detection (``observe.detect_targets``) on the defocused field, against
    the truth (the chief rays' image centroids): the field's mean error within BIAS_PX, as in
    focus; every disc found."""
    from dltlab.check import observe

    out = {}
    for key in ("sharp", "blur"):
        img, iop, eop, dist, _ = renders[key]
        sc = renders[f"{key}_sc"]
        det, _ = observe.detect_targets(sc, img)
        assert sorted(det.ids) == sorted(sc.ids)
        res = det.uv - _truth(sc, iop, eop, dist)[[sc.ids.index(i) for i in det.ids]]
        out[key] = res
        print(f"\n{renders['camera']} {key}: mean error ({res[:, 0].mean():+.4f}, {res[:, 1].mean():+.4f}) px, "
              f"|mean| {np.linalg.norm(res.mean(0)):.4f} px, RMS {np.sqrt((res ** 2).sum(1).mean()):.4f} px")
    assert np.linalg.norm(out["blur"].mean(0)) <= BIAS_PX
    assert np.linalg.norm(out["sharp"].mean(0)) <= BIAS_PX
    # a radial bias (centres pulled in or pushed out with the blur) cancels in the mean
    # vector over a centred field: bound the mean radial component too
    img, iop, eop, dist, _ = renders["blur"]
    sc = renders["blur_sc"]
    det, _ = observe.detect_targets(sc, img)
    t = _truth(sc, iop, eop, dist)[[sc.ids.index(i) for i in det.ids]]
    out_dir = t - np.array([(sc.width_px - 1) / 2, (sc.height_px - 1) / 2])
    radial = (out["blur"] * out_dir).sum(1) / np.linalg.norm(out_dir, axis=1)
    print(f"{renders['camera']} blur: mean radial error {radial.mean():+.4f} px")
    assert abs(radial.mean()) <= BIAS_PX


@pytest.mark.parametrize("camera", ["native", "osl"])
def test_a_camera_placed_without_an_aperture_renders_as_before(camera, tmp_path):
    """A scene without the key renders byte for byte as a camera never given an aperture: the
    same camera placed with the aperture and then without it turns Blender's depth of field
    off and gets the pinhole shader back (the add-on applies scenes to the user's camera).
    The dataset's camera description (``describe``) carries the lens only while it is on."""
    import bpy
    import cv2

    from dltlab.blender import build, render
    from dltlab.blender import camera as bcam
    from dltlab.blender.camera import osl

    sc, blurred = _field(camera, False, IDENTITY_SAMPLES), _field(camera, True, IDENTITY_SAMPLES)
    bscene, cam = build.fresh_scene(sc)
    assert not cam.data.dof.use_dof
    render.render_still(bscene, tmp_path / "never.png")
    for s in (blurred, sc):
        bcam.place(cam, bscene, s.iop, s.eop, s.width_px, s.height_px, s.pitch_mm, s.origin, s.camera_model,
                   s.dist, s.aperture)
        bpy.context.view_layer.update()
        if s is blurred:
            render.render_still(bscene, tmp_path / "defocused.png")
            assert bcam.describe(cam, bscene)["dof"]["aperture_fstop"] == pytest.approx(F_NUMBER, rel=1e-7)
    render.render_still(bscene, tmp_path / "after.png")
    assert "dof" not in bcam.describe(cam, bscene)     # a pinhole's description is as before
    a, b, c = (cv2.imread(str(tmp_path / f"{n}.png"), cv2.IMREAD_UNCHANGED) for n in ("never", "after", "defocused"))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)                    # the aperture did change the render
    assert bcam.read_aperture(cam) is None
    if camera == "osl":
        assert cam.data.custom_shader.as_string() == osl.SHADER
