"""Printed targets (``targets.material: "printed"``, ``blender.targets``): matte prints on a
textured background plane under the scene's light. The render is lit and shaded as the
light predicts (each print's level is its albedo times the irradiance over pi, the
background's within its albedo range, a target's shadow where the light's direction puts
it); the truth is the emissive scene's; the check detects printed discs and markers
against it, rendering the whole frame; and an emissive scene renders as before."""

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

LEVEL_RTOL = 0.03       # a print's level against albedo x irradiance / pi: the bounces add under 1 %
BACKGROUND_RTOL = 0.05  # the background's, against its albedo range: beside a target, what its back reflects
SHADOW_LEVEL = 0.1      # a shadow is darker than this share of the darkest lit background could be
CHECK_RMS_PX = 0.05     # the check's default tolerance (scene_file.DEFAULT_DETECTION_RMS_PX)


def _discs(material="printed", light=None):
    d = json.loads(SMALL.read_text())
    if material is not None:
        d["targets"]["material"] = material
    if light is not None:
        d["light"] = light
    return d


def _aruco_small():
    """The 640 x 480 ArUco field of tests/blender/test_camera_and_loop.py: 12 markers on three levels."""
    from dltlab import fields
    from dltlab.core import Eop, Iop

    iop, eop = Iop(0.01, -0.02, 6.0, 6.0), Eop.from_degrees(0.0, 0.0, 2.0, 3.0, -2.0, 10.0)
    uv = fields.grid_px(4, 3, (100, 90), (140, 140), (5, 5), np.random.default_rng(2))
    levels = np.array([0.0, 0.2, 0.4])[fields.checker(3, 4, 3)]
    pts = fields.points_json(fields.back_project(uv, levels, iop, eop, 640, 480, 0.01), first_id=30)
    return {"name": "aruco-small",
            "camera": {"xp_mm": 0.01, "yp_mm": -0.02, "cx_mm": 6.0, "cy_mm": 6.0, "alpha_rad": 0.0, "X0": 0.0,
                       "Y0": 0.0, "Z0": 2.0, "omega_deg": 3.0, "phi_deg": -2.0, "kappa_deg": 10.0,
                       "width_px": 640, "height_px": 480, "pixel_pitch_mm": 0.01},
            "targets": {"kind": "aruco", "size": 0.22, "points": pts, "material": "printed"},
            "render": {"engine": "CYCLES", "samples": 16, "seed": 0}}


def _render(sc, path):
    from dltlab.blender import build, camera, render

    bscene, cam = build.fresh_scene(sc)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    render.render_still(bscene, path)
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint16 and img.shape == (sc.height_px, sc.width_px)
    return img.astype(float) / 65535.0, iop, eop


def _px(sc, X, iop, eop):
    from dltlab.core.frames import project_to_pixels

    return project_to_pixels(np.atleast_2d(X), iop, eop, sc.width_px, sc.height_px, sc.pitch_mm).uv


def _mean3(img, uv):
    """The 3 x 3 pixels' mean around each of uv (M, 2)."""
    out = []
    for u, v in np.rint(uv).astype(int):
        out.append(img[v - 1:v + 2, u - 1:u + 2].mean())
    return np.array(out)


def _shading(sc):
    """(unit target normals (N, 3), unit direction to the light, the background's unit
    normal, its corners): what predicts the levels."""
    from dltlab.blender import targets

    n = sc.target_normals()
    quad, _ = targets.background_quad(sc)
    return n / np.linalg.norm(n, axis=1)[:, None], targets.light_direction(sc), sc.eop.R_image_to_ground[:, 2], quad


@pytest.fixture(scope="module")
def sun_render(tmp_path_factory):
    sc = scene_file.validate(_discs(), "printed small discs")
    img, iop, eop = _render(sc, tmp_path_factory.mktemp("printed") / "sun.png")
    return sc, img, iop, eop


def test_printed_discs_are_shaded_as_the_sun_predicts(sun_render):
    """Under the sun (strength S W/m^2, Blender's irradiance), the white dot's centre reads
    0.8 S cos(i) / pi and its black ring 0.04 S cos(i) / pi, i each target's own incidence,
    to LEVEL_RTOL; the lit background lies within its albedo range (0.08 to 0.36) times
    S cos(i_background) / pi. So white > background > black, and the levels follow each
    target's tilt to the light: the image is shaded, not emission."""
    from dltlab.blender import targets

    sc, img, iop, eop = sun_render
    n, light, n_bg, _ = _shading(sc)
    S = sc.light["strength"]
    cos_i = n @ light
    assert (cos_i > 0.5).all()                              # every front face lit (the light's cone)
    centre = _px(sc, sc.points, iop, eop)
    white = _mean3(img, centre)
    assert np.allclose(white, targets.PRINT_WHITE_ALBEDO * S * cos_i / np.pi, rtol=LEVEL_RTOL), white
    # the ring's middle, on the side of each disc the camera's image +x points to
    ring_r = 0.25 * (1 + targets.PRINTED_RING_FACTOR) * sc.target_size
    ring = _px(sc, sc.points + ring_r * sc.eop.R_image_to_ground[:, 0], iop, eop)
    black = _mean3(img, ring)
    assert np.allclose(black, targets.PRINT_BLACK_ALBEDO * S * cos_i / np.pi, rtol=3 * LEVEL_RTOL), black
    assert np.ptp(white) > 0.01                             # tilted differently, lit differently

    lo, hi = (a * S * float(n_bg @ light) / np.pi for a in targets.BACKGROUND_ALBEDO_RANGE)
    clear = _background_mask(sc, img.shape, iop, eop)
    bg = img[clear]
    assert clear.mean() > 0.5
    assert lo * (1 - BACKGROUND_RTOL) <= bg.min() and bg.max() <= hi * (1 + BACKGROUND_RTOL), (bg.min(), bg.max())
    assert white.min() > np.percentile(bg, 99) and np.percentile(bg, 1) > black.max()


def _shadow_centres(sc, iop, eop):
    """(N, 2) the pixel of each target's shadow centre on the background plane: its point
    moved along the light's direction, away from the light, onto the plane."""
    _, light, n_bg, quad = _shading(sc)
    t = ((sc.points - quad[0]) @ n_bg) / (light @ n_bg)
    return _px(sc, sc.points - t[:, None] * light, iop, eop)


def _ring_px(sc, iop, eop, depth=None):
    """(N,) each printed disc's outer radius in pixels at its own depth (or, a float, at ``depth``)."""
    from dltlab.blender import targets

    d = -(sc.points - sc.eop.centre) @ sc.eop.R_image_to_ground[:, 2] if depth is None else depth
    return 0.5 * targets.PRINTED_RING_FACTOR * sc.target_size * iop.cx / sc.pitch_mm / d


def _background_mask(sc, shape, iop, eop):
    """Pixels clear of every printed disc and of every shadow (grown by 3 px and by half
    the shadow's radius for its stretch on the plane)."""
    from dltlab.blender import targets

    _, depth = targets.background_quad(sc)
    mask = np.ones(shape, np.uint8)
    for (u, v), r in zip(_px(sc, sc.points, iop, eop), _ring_px(sc, iop, eop)):
        cv2.circle(mask, (int(round(u)), int(round(v))), int(np.ceil(r + 3)), 0, -1)
    r_shadow = _ring_px(sc, iop, eop, depth)
    for u, v in _shadow_centres(sc, iop, eop):
        if np.isfinite(u) and abs(u) < 1e5 and abs(v) < 1e5:
            cv2.circle(mask, (int(round(u)), int(round(v))), int(np.ceil(2.5 * r_shadow + 3)), 0, -1)
    edge = 3
    mask[:edge], mask[-edge:], mask[:, :edge], mask[:, -edge:] = 0, 0, 0, 0
    return mask.astype(bool)


def test_each_shadow_falls_where_the_light_puts_it(sun_render):
    """Every target's shadow whose centre the camera sees (no target before it) is darker
    than SHADOW_LEVEL of the darkest the lit background can be (its least albedo, 0.08):
    the world is black, so a shadow has only what the prints reflect into it."""
    from dltlab.blender import targets

    sc, img, iop, eop = sun_render
    _, light, n_bg, _ = _shading(sc)
    centre, shadow = _px(sc, sc.points, iop, eop), _shadow_centres(sc, iop, eop)
    ring = _ring_px(sc, iop, eop)
    H, W = img.shape
    seen = []
    for k, (u, v) in enumerate(shadow):
        inside = 5 <= u < W - 5 and 5 <= v < H - 5
        clear = (np.linalg.norm(centre - (u, v), axis=1) > ring + 3).all()   # no target hides it
        if inside and clear:
            seen.append(k)
    assert len(seen) >= 5, seen                              # seed 0's sun throws most shadows into view
    darkest_lit = targets.BACKGROUND_ALBEDO_RANGE[0] * sc.light["strength"] * float(n_bg @ light) / np.pi
    level = _mean3(img, shadow[seen])
    assert (level < SHADOW_LEVEL * darkest_lit).all(), level


def test_an_area_light_lights_as_the_inverse_square_predicts(tmp_path):
    """An area light's power makes its irradiance at the targets' centroid the strength;
    each white dot then reads 0.8 S (d0 / d)^2 cos(i) cos(e) / pi, d its distance to the
    light (d0 the centroid's), i its incidence and e the emission angle off the light's
    axis, to twice LEVEL_RTOL (the disc light is a quarter of its distance across, not a point)."""
    from dltlab.blender import targets

    sc = scene_file.validate(_discs(light={"kind": "area", "seed": 3, "strength": 2.0}), "area")
    img, iop, eop = _render(sc, tmp_path / "area.png")
    n, light, _, _ = _shading(sc)
    centroid = sc.points.mean(axis=0)
    d0 = float(np.linalg.norm(sc.eop.centre - centroid))
    pos = centroid + d0 * light
    to = pos - sc.points
    d = np.linalg.norm(to, axis=1)
    cos_i, cos_e = np.einsum("ij,ij->i", n, to / d[:, None]), (to / d[:, None]) @ light
    E = sc.light["strength"] * (d0 / d) ** 2 * cos_i * cos_e
    white = _mean3(img, _px(sc, sc.points, iop, eop))
    assert np.allclose(white, targets.PRINT_WHITE_ALBEDO * E / np.pi, rtol=2 * LEVEL_RTOL), (white, E)


def test_the_truth_is_the_emissive_scenes(tmp_path):
    """The same camera read back and the same target transforms, so the same true
    projections, printed or emissive; the printed scene adds a background plane behind the
    farthest target and the light, and nothing to the targets' collection."""
    from dltlab.blender import build, camera, targets
    from dltlab.check import observe

    got = {}
    for material in ("emissive", "printed"):
        sc = scene_file.validate(_discs(material), material)
        bscene, cam = build.fresh_scene(sc)
        iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
        objs = sorted(bscene.collection.children[targets.COLLECTION].objects, key=lambda o: o["dltlab_id"])
        got[material] = (observe.true_projections(sc, iop, eop), [np.array(o.matrix_world) for o in objs],
                         bscene.collection.children.get(targets.SURROUNDINGS))
    (e_det, e_M, e_sur), (p_det, p_M, p_sur) = got["emissive"], got["printed"]
    assert e_det.ids == p_det.ids and np.array_equal(e_det.uv, p_det.uv)
    assert len(e_M) == len(p_M) == len(sc.ids) and all(np.array_equal(a, b) for a, b in zip(e_M, p_M))
    assert e_sur is None and sorted(o.type for o in p_sur.objects) == ["LIGHT", "MESH"]
    R, C = sc.eop.R_image_to_ground, sc.eop.centre
    quad, depth = targets.background_quad(sc)
    ring = 0.5 * targets.PRINTED_RING_FACTOR * sc.target_size
    assert np.allclose((quad - C) @ -R[:, 2], depth)           # it faces the camera ...
    assert depth > ((sc.points - C) @ -R[:, 2]).max() + 2 * ring   # ... well behind every target


@pytest.mark.parametrize("light", [{"kind": "sun"}, {"kind": "area"}], ids=["sun", "area"])
def test_the_check_on_printed_discs_passes_against_the_truth(light, tmp_path):
    """The check on the printed small-disc field, under a sun and under an area light (which
    lights each dot unevenly): every disc detected and the detection RMS against the true
    projection within the check's tolerance; the whole frame rendered, with the reason."""
    from dltlab.check import loop

    sc = scene_file.validate(_discs(light=light), "printed small discs")
    rep = loop.run_check(None, tmp_path, progress=False, scene_obj=sc)
    assert rep["render_path"] == {"path": "full frame", "why": regions.whole_frame_reason(sc)}
    assert rep["targets"]["used"] == len(sc.ids), rep["targets"]
    assert rep["detection_rms_px"] < CHECK_RMS_PX and rep["pass"], (rep["detection_rms_px"], rep["failures"])


SHADOWED_MARKER = 36     # the small ArUco field's marker that the sun of seed 0 shadows in part


def test_the_check_on_printed_markers_passes_against_the_truth(tmp_path):
    """The same on the small ArUco field, printed: the 11 markers in full light used, RMS
    within the tolerance; the one a neighbour's shadow crosses excluded with that reason
    (with it, its centre was 0.37 px off)."""
    from dltlab.check import loop

    sc = scene_file.validate(_aruco_small(), "printed aruco")
    rep = loop.run_check(None, tmp_path, progress=False, scene_obj=sc)
    assert rep["render_path"]["path"] == "full frame"
    t = rep["targets"]
    assert t["used"] == 11 and t["missing"] == [] and [e["id"] for e in t["excluded"]] == [SHADOWED_MARKER]
    assert t["excluded"][0]["reason"].startswith("a shadow falls across it"), t["excluded"]
    assert rep["detection_rms_px"] < CHECK_RMS_PX and rep["pass"], (rep["detection_rms_px"], rep["failures"])


def test_the_marker_excluded_for_a_shadow_is_the_one_in_a_shadow(tmp_path):
    """The same field rendered with the light's shadows on and off: the pixels a shadow
    darkens cover a tenth of that marker's outline and under 2 % of any other's; without
    shadows the detection excludes no marker."""
    from dltlab import target_geometry
    from dltlab.blender import build, camera, render
    from dltlab.check import observe
    from dltlab.core.frames import project_to_pixels
    from dltlab.detect import read_image

    sc = scene_file.validate(_aruco_small(), "printed aruco")
    bscene, cam = build.fresh_scene(sc)
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    render.render_still(bscene, tmp_path / "on.png")
    for o in bscene.objects:
        if o.type == "LIGHT":
            o.data.use_shadow = False
    render.render_still(bscene, tmp_path / "off.png")
    on, off = read_image(tmp_path / "on.png"), read_image(tmp_path / "off.png")
    shadow = off - on > 0.5 * off
    share = {}
    for pid, outline in zip(sc.ids, target_geometry.target_outlines(sc)):
        uv = project_to_pixels(outline, iop, eop, sc.width_px, sc.height_px, sc.pitch_mm).uv
        inside = np.zeros(on.shape, np.uint8)
        cv2.fillConvexPoly(inside, np.round(uv).astype(np.int32), 1)
        share[pid] = float(shadow[inside.astype(bool)].mean())
    assert share.pop(SHADOWED_MARKER) > 0.1 and max(share.values()) < 0.02, share
    det, _ = observe.detect_targets(sc, off)
    assert len(det.ids) == 12 and not det.excluded, det.excluded


def test_an_emissive_scene_renders_as_before(tmp_path):
    """"emissive" declared renders byte for byte as the key absent; and an emissive scene
    applied over a printed one (the add-on re-applies scene files to the user's scene)
    removes the background and the light and the bounces: the render is the same bytes."""
    from dltlab.blender import build, render, targets

    plain = scene_file.validate(_discs(material=None), "no key")
    a, _, _ = _render(plain, tmp_path / "absent.png")
    b, _, _ = _render(scene_file.validate(_discs("emissive"), "emissive"), tmp_path / "emissive.png")
    assert np.array_equal(a, b) and a.max() > 0.9

    bscene, cam = build.fresh_scene(scene_file.validate(_discs(), "printed"))
    build.apply_scene(plain, bscene, cam, pack=False)
    assert targets.SURROUNDINGS not in bscene.collection.children
    assert not [o for o in bscene.objects if o.type == "LIGHT"] and bscene.cycles.max_bounces == 0
    render.render_still(bscene, tmp_path / "over.png")
    c = cv2.imread(str(tmp_path / "over.png"), cv2.IMREAD_UNCHANGED).astype(float) / 65535.0
    assert np.array_equal(a, c)


def test_printed_targets_render_the_whole_frame():
    """The region path needs the black world; printed targets lie on a lit plane."""
    sc = scene_file.validate(_discs(), "printed")
    why = regions.whole_frame_reason(sc)
    assert why and "printed targets" in why
    assert regions.whole_frame_reason(scene_file.validate(_discs("emissive"), "emissive")) is None


def _printed_dot(shape, centre, radius_px, gradient_per_px, patch=None, supersample=8):
    """A synthetic printed dot (white 0.8 on a black ring 0.04 twice its radius, on a grey
    0.2 background) under light falling off along +x by ``gradient_per_px``, each pixel the
    mean of supersample^2 points; ``patch`` (u, v, radius): a bright background patch (0.5)."""
    H, W = shape
    s = supersample
    yy, xx = (np.mgrid[0:H * s, 0:W * s] + 0.5) / s - 0.5
    r = np.hypot(xx - centre[0], yy - centre[1])
    albedo = np.where(r < radius_px, 0.8, np.where(r < 2 * radius_px, 0.04, 0.2))
    if patch is not None:
        albedo = np.where(np.hypot(xx - patch[0], yy - patch[1]) < patch[2], 0.5, albedo)
    lit = albedo * (1 + gradient_per_px * (xx - centre[0]))
    return lit.reshape(H, s, W, s).mean(axis=(1, 3))


def test_a_printed_dot_is_found_on_its_ring_and_a_bright_patch_is_not():
    """``dark_surround``: the dot (on its black ring) is kept and the background's bright
    patch (above the threshold too, on grey) is not. Light falling off by 1 % a pixel
    along x (12 % across the dot) moves the coverage centroid by under 0.01 px (measured
    0.006), where weighing by the level (the emissive rule) moves it by 0.1 px towards the light."""
    from dltlab.detect.blobs import find_components

    centre = (40.3, 31.7)
    got = {}
    for gradient in (0.0, 0.01):
        img = _printed_dot((64, 96), centre, 6.0, gradient, patch=(80.0, 20.0, 5.0)).astype(np.float32)
        printed, plain = find_components(img, dark_surround=True), find_components(img)
        assert len(plain.centroids) == 2 and len(printed.centroids) == 1
        assert np.linalg.norm(printed.centroids[0] - centre) < 0.01
        dot = np.argmin(np.linalg.norm(plain.centroids - centre, axis=1))    # not the patch
        got[gradient] = printed.centroids[0], plain.centroids[dot]
    printed_shift, plain_shift = (got[0.01][k] - got[0.0][k] for k in (0, 1))
    assert np.linalg.norm(printed_shift) < 0.01, printed_shift
    assert plain_shift[0] > 0.05 and abs(plain_shift[1]) < 0.01, plain_shift


def test_a_printed_dot_too_small_for_its_window_is_dropped():
    """A dot of image radius 3 px has a black ring (3 px wide) inside the centroid window
    (3 px beyond the component): its surround reads as the background's and it is dropped,
    as the docs say; one of 3.5 px is found."""
    from dltlab.detect.blobs import find_components

    for radius_px, found in ((3.0, 0), (3.5, 1)):
        img = (0.9 * _printed_dot((48, 48), (23.3, 24.1), radius_px, 0.0)).astype(np.float32)
        assert len(find_components(img).centroids) == 1
        assert len(find_components(img, dark_surround=True).centroids) == found, radius_px
