"""Targets hiding targets, without Blender: the check's detection on rendered 3-D fields,
and the polygon geometry it decides occlusion with (``detect.occlusion``).

The fields (``occluded_synthetic``) are regular grids in the ground on several heights,
seen up to 60 degrees obliquely, so nearer markers or discs hide parts of farther ones;
``check.observe.detect_targets`` runs on them as ``dltlab check`` runs it. The geometry
is checked against computations that share nothing with it: scipy's convex hull,
linear programming, dense point sampling and a pinhole camera written out by hand.
"""

import dataclasses
import functools

import cv2
import numpy as np
import pytest
from occluded_synthetic import random_occluded_scene, render_scene
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from dltlab import scene_file, target_geometry
from dltlab.check.observe import CameraModel, detect_targets
from dltlab.core.dlt import dlt_from_orientation
from dltlab.core.frames import comparator_to_pixel, project_to_pixels
from dltlab.core.targets import disc_image_centres, disc_image_ellipses
from dltlab.detect import detect_aruco
from dltlab.detect import occlusion as occ
from dltlab.detect.aruco import polygon_mask

WRONG_PX = 1.0

# --------------------------------------------------------------------------- the fields

# Seeds of random_occluded_scene (np.random.default_rng(seed)), chosen for a few seconds in
# all, each with targets hidden: 26-66 markers a field at 11-48 degrees of tilt, fields 0 and
# 2 with the approximation at the full tolerance (3 deg, 5 %, 2 %) at once; 94-108 discs a
# field at 24-43 degrees, field 15 at the full tolerance.
ARUCO_SEEDS = [0, 2, 4, 30]
DISC_SEEDS = [5, 13, 15]


@functools.cache
def _field(kind, seed, sizes_in_range=True):
    data = random_occluded_scene(np.random.default_rng(seed), kind, sizes_in_range=sizes_in_range)
    sc = scene_file.validate(data, f"{kind} field {seed}")
    return sc, render_scene(sc)


@functools.cache
def _detected(kind, seed, sizes_in_range=True):
    sc, img = _field(kind, seed, sizes_in_range)
    det, _ = detect_targets(sc, img)
    return sc, det


def _truth(sc):
    return project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm).uv


def _errors(sc, det, truth):
    index = {pid: k for k, pid in enumerate(sc.ids)}
    return np.array([np.linalg.norm(u - truth[index[i]]) for i, u in zip(det.ids, det.uv)])


def _image_outlines(sc):
    """(N, K, 2) every target's outline (a marker's quiet zone, a disc), true camera."""
    out = target_geometry.target_outlines(sc, disc_points=64)
    n, k = out.shape[:2]
    uv = project_to_pixels(out.reshape(-1, 3), sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm).uv
    return uv.reshape(n, k, 2)


def _overlaps_in_truth(sc, min_px2=0.5):
    """{(i, j): shared area px^2} for the pairs of targets whose true images (outlines, the
    quiet zone included) share more than ``min_px2``, from the outlines rasterised at 1/8 px
    (not from the module under test)."""
    px = _image_outlines(sc)
    centre = px.mean(axis=1)
    radius = np.linalg.norm(px - centre[:, None], axis=2).max(axis=1)
    s = 8
    out = {}
    for i in range(len(px)):
        for j in range(i + 1, len(px)):
            if np.linalg.norm(centre[i] - centre[j]) >= radius[i] + radius[j]:
                continue
            lo = np.floor(np.minimum(px[i].min(0), px[j].min(0))) - 1
            hi = np.ceil(np.maximum(px[i].max(0), px[j].max(0))) + 2
            a = np.zeros((int(hi[1] - lo[1]) * s, int(hi[0] - lo[0]) * s), np.uint8)
            b = a.copy()
            for img, q in ((a, px[i]), (b, px[j])):
                cv2.fillConvexPoly(img, np.round(((q - lo + 0.5) * s - 0.5) * 16).astype(np.int32), 1, cv2.LINE_8, 4)
            shared = float((a & b).sum()) / s ** 2
            if shared > min_px2:
                out[(i, j)] = shared
    return out


def _used_behind_another(sc, det):
    """[(id, the nearer one's id, shared px^2)] for every matched target whose image a nearer
    target's overlaps (targets face up under a camera above them all: the higher is nearer)."""
    used = set(det.ids)
    out = []
    for (i, j), shared in _overlaps_in_truth(sc).items():
        front, back = (i, j) if sc.points[i, 2] > sc.points[j, 2] else (j, i)
        if sc.ids[back] in used:
            out.append((sc.ids[back], sc.ids[front], round(shared, 1)))
    return out


@pytest.mark.parametrize("kind", ["aruco", "disc"])
def test_random_fields_are_the_scenes_asked_for(kind):
    sizes = {"aruco": (22.0, 60.0), "disc": (8.0, 25.0)}[kind]
    full = 0
    for seed in range(24):
        data = random_occluded_scene(np.random.default_rng(seed), kind)
        sc = scene_file.validate(data)
        cam, ap = data["camera"], data["approximate"]
        assert 0 <= cam["omega_deg"] <= 60 and cam["alpha_rad"] == 0 and cam["cx_mm"] != cam["cy_mm"]
        assert abs(cam["xp_mm"]) <= 0.03 * cam["width_px"] * cam["pixel_pitch_mm"] and cam["xp_mm"] != 0
        assert 2 <= len(np.unique(sc.points[:, 2])) <= 5 and len(sc.ids) == len(set(sc.ids))
        assert (sc.target_normals() == [0, 0, 1]).all()
        if kind == "aruco":
            assert max(sc.ids) < 250
        _, axes = disc_image_ellipses(dlt_from_orientation(sc.iop, sc.eop), sc.points, sc.target_normals(),
                                      sc.target_size / 2)
        across = 2 * axes[:, 0] / sc.pitch_mm
        assert sizes[0] <= across.min() and across.max() <= sizes[1]
        dist = np.linalg.norm(sc.eop.centre)          # from the ground origin the camera is aimed at
        assert ap["angle_deg"] <= 3 and ap["position"] <= 0.05 * dist * (1 + 1e-12) and ap["focal_fraction"] <= 0.02
        full += ap["angle_deg"] == 3 and ap["focal_fraction"] == 0.02
    assert 4 <= full <= 14                          # about a third of 24


@pytest.mark.parametrize("kind,seed", [("aruco", s) for s in ARUCO_SEEDS] + [("disc", s) for s in DISC_SEEDS])
def test_the_painters_order_is_the_true_one_where_targets_overlap(kind, seed):
    # the renderer draws far to near by centre depth; for targets facing up under a camera
    # above them all, the truth along every shared ray is simpler: the higher one is nearer.
    # Were the two to disagree on an overlapping pair, the test images would be wrong.
    sc, _ = _field(kind, seed)
    assert sc.eop.Z0 > sc.points[:, 2].max()
    depth = -(sc.points - sc.eop.centre) @ sc.eop.R_image_to_ground[:, 2]
    pairs = _overlaps_in_truth(sc)
    assert pairs, "no target overlaps another: the field does not test occlusion"
    for i, j in pairs:
        zi, zj = sc.points[i, 2], sc.points[j, 2]
        assert zi != zj, f"targets {sc.ids[i]} and {sc.ids[j]} overlap on one level"
        assert (depth[i] < depth[j]) == (zi > zj), (sc.ids[i], sc.ids[j])


def test_rendered_markers_read_as_their_ids_in_blenders_orientation():
    # OpenCV reads a mirrored marker as no id, another one or (a code that is its own mirror
    # image turned) its own, and a turned one as its own: only the corners' order tells. Its
    # corner 0 (the pattern's top-left) must be the marker frame's (-x, +y) corner, where
    # Blender's texture puts the image's first row and column
    sc, img = _field("aruco", ARUCO_SEEDS[0])
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_250)
    corners, ids, _ = cv2.aruco.ArucoDetector(d).detectMarkers(np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8))
    assert ids is not None
    assert set(ids.ravel().tolist()) <= set(sc.ids)
    index = {pid: k for k, pid in enumerate(sc.ids)}
    F = target_geometry.target_frames(sc)
    h = sc.target_size / 2
    local = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])        # OpenCV's order, from the top-left
    square = sc.points[:, None] + np.einsum("nij,kj->nki", F[:, :, :2], local)
    true = project_to_pixels(square.reshape(-1, 3), sc.iop, sc.eop, sc.width_px, sc.height_px,
                             sc.pitch_mm).uv.reshape(-1, 4, 2)
    truth = _truth(sc)
    at_home = 0
    for c, i in zip(corners, ids.ravel()):
        q = c.reshape(4, 2)
        k = index[int(i)]
        if np.linalg.norm(q.mean(axis=0) - truth[k]) < 1.0:        # not a partly hidden one
            at_home += 1
            nearest = np.linalg.norm(q[:, None] - true[k][None], axis=2).argmin(axis=1)
            assert nearest.tolist() == [0, 1, 2, 3], (int(i), nearest)
    assert at_home >= 15


def _assert_every_unused_has_a_reason(sc, det):
    groups = [list(det.ids), list(det.excluded), list(det.missing), list(det.ambiguous), list(det.duplicated)]
    flat = [i for g in groups for i in g]
    assert len(flat) == len(set(flat)), f"a target in two groups: {groups}"
    unused = det.unused()
    assert not set(det.ids) & set(unused)
    missing = [i for i in sc.ids if i not in det.ids and not (i in unused and unused[i][1].strip())]
    assert not missing, f"targets neither used nor explained: {missing}"
    return unused


# Measured on these fields (this renderer, supersample 4, blur 0.5): ArUco centres against
# the true projection, median 0.008-0.017 px per field, worst 0.043-0.103 px; disc centroids
# against their true image centres (the ellipse centre: the centroid of a uniformly bright
# ellipse; the check corrects the eccentricity only later, 0.05-0.09 px here), median
# 0.010-0.012 px, worst 0.022-0.035 px. The bounds are at least twice the worst field's.
ARUCO_MEDIAN_PX, ARUCO_MAX_PX = 0.04, 0.2
DISC_MEDIAN_PX, DISC_MAX_PX = 0.025, 0.07


@pytest.mark.parametrize("seed", ARUCO_SEEDS)
def test_aruco_fields_with_hidden_markers(seed):
    sc, det = _detected("aruco", seed)
    truth = _truth(sc)
    err = _errors(sc, det, truth)
    assert len(det.ids) >= 12, len(det.ids)                    # enough for the check's DLT
    wrong = [(i, round(float(e), 2)) for i, e in zip(det.ids, err) if e > WRONG_PX]
    assert not wrong, f"matched away from their own target: {wrong}"
    unused = _assert_every_unused_has_a_reason(sc, det)
    assert any("hidden" in why for _, why in unused.values())
    assert not _used_behind_another(sc, det)
    assert np.median(err) < ARUCO_MEDIAN_PX and err.max() < ARUCO_MAX_PX, (np.median(err), err.max())


@pytest.mark.parametrize("seed", DISC_SEEDS)
def test_disc_fields_with_hidden_discs(seed):
    sc, det = _detected("disc", seed)
    truth = _truth(sc)
    err = _errors(sc, det, truth)
    assert len(det.ids) >= 12, len(det.ids)
    wrong = [(i, round(float(e), 2)) for i, e in zip(det.ids, err) if e > WRONG_PX]
    assert not wrong, f"matched away from their own target: {wrong}"
    unused = _assert_every_unused_has_a_reason(sc, det)
    assert any("hidden" in why for _, why in unused.values())
    assert not _used_behind_another(sc, det)
    L = dlt_from_orientation(sc.iop, sc.eop)
    centres = comparator_to_pixel(disc_image_centres(L, sc.points, sc.target_normals(), sc.target_size / 2),
                                  sc.width_px, sc.height_px, sc.pitch_mm)
    err_c = _errors(sc, det, centres)
    assert np.median(err_c) < DISC_MEDIAN_PX and err_c.max() < DISC_MAX_PX, (np.median(err_c), err_c.max())


# --------------------------------------------------------------------------- occlusion.py

def _random_convex(rng, centre, scale, n=8):
    return occ.hull(centre + rng.normal(size=(n, 2)) * scale)


def _signed(P):
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _inside(P, pts, tol=0.0):
    """(M,) whether points lie in convex polygon P, from scipy's hull facets."""
    eq = ConvexHull(P).equations                   # n . x + offset <= 0 inside
    return (pts @ eq[:, :2].T + eq[:, 2] <= tol).all(axis=1)


def test_hull_is_scipys_counter_clockwise():
    rng = np.random.default_rng(1)
    for _ in range(50):
        pts = rng.normal(size=(int(rng.integers(3, 40)), 2)) * rng.uniform(1, 100) + rng.uniform(-500, 500, 2)
        pts = np.vstack([pts, pts[:3], [[np.nan, 1.0]]])          # duplicates and a NaN point
        h = occ.hull(pts)
        ref = ConvexHull(pts[np.isfinite(pts).all(axis=1)])
        v = ref.points[ref.vertices]
        assert len(h) == len(v)
        # the same vertices, to float32 (the module's hull is OpenCV's, in float32: docstring)
        d = np.linalg.norm(h[:, None] - v[None], axis=2)
        assert d.min(axis=1).max() < 1e-6 * np.abs(v).max() and d.min(axis=0).max() < 1e-6 * np.abs(v).max()
        assert _signed(h) > 0
    assert occ.hull([[0, 0], [1, 1], [2, 2], [3, 3]]).shape == (0, 2)       # collinear
    assert occ.hull([[0, 0], [0, 0], [1, 0]]).shape == (0, 2)


def test_area_is_the_polygons_in_either_orientation():
    assert occ.area([[0, 0], [4, 0], [0, 3]]) == pytest.approx(6.0)
    assert occ.area([[0, 0], [0, 3], [4, 0]]) == pytest.approx(6.0)
    rng = np.random.default_rng(2)
    for _ in range(30):
        P = _random_convex(rng, rng.uniform(-50, 50, 2), rng.uniform(1, 30), 12)
        assert occ.area(P) == pytest.approx(ConvexHull(P).volume, rel=1e-12)
        assert occ.area(P[::-1]) == pytest.approx(ConvexHull(P).volume, rel=1e-12)


def test_clip_by_hand():
    A = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    B = A + 1
    for P, Q in ((A, B), (A[::-1], B), (A, B[::-1])):
        C = occ.clip(P, Q)
        assert {tuple(np.round(p, 12)) for p in C} == {(1, 1), (2, 1), (2, 2), (1, 2)}
        assert _signed(C) > 0
    inner = 0.5 + 0.5 * A
    assert occ.area(occ.clip(A, inner)) == pytest.approx(1.0)
    assert occ.area(occ.clip(inner, A)) == pytest.approx(1.0)
    assert occ.clip(A, A + [3, 0]).shape == (0, 2)


def test_clip_area_against_dense_sampling():
    rng = np.random.default_rng(3)
    n = 400
    for _ in range(25):
        P = _random_convex(rng, [0, 0], 10)
        Q = _random_convex(rng, rng.uniform(-15, 15, 2), rng.uniform(3, 15))
        lo = np.minimum(P.min(0), Q.min(0))
        hi = np.maximum(P.max(0), Q.max(0))
        step = (hi - lo) / n
        g = np.stack(np.meshgrid(*[lo[k] + (np.arange(n) + 0.5) * step[k] for k in range(2)]), -1).reshape(-1, 2)
        estimate = (_inside(P, g) & _inside(Q, g)).sum() * step.prod()
        C = occ.clip(P, Q)
        # a sample near an edge is misclassified by at most half a cell: perimeter x cell
        tol = (ConvexHull(P).area + ConvexHull(Q).area) * step.max()
        assert occ.area(C) == pytest.approx(estimate, abs=tol)
        if len(C):
            assert _signed(C) > 0
            assert _inside(P, C, 1e-9).all() and _inside(Q, C, 1e-9).all()


def _lp_separation(P, Q):
    """The largest t for which a point lies at least t inside both convex polygons (their
    facets as unit half-planes): > 0 they overlap, < 0 they are apart."""
    eq = np.vstack([ConvexHull(P).equations, ConvexHull(Q).equations])
    A = np.column_stack([eq[:, :2], np.ones(len(eq))])
    res = linprog([0, 0, -1], A_ub=A, b_ub=-eq[:, 2], bounds=[(None, None), (None, None), (None, 1e3)])
    return -res.fun


def test_convex_overlap_against_linear_programming():
    rng = np.random.default_rng(4)
    seen = {True: 0, False: 0}
    for _ in range(150):
        P = _random_convex(rng, [0, 0], 5, 6)
        Q = _random_convex(rng, rng.uniform(-20, 20, 2), rng.uniform(1, 8), 6)
        t = _lp_separation(P, Q)
        if abs(t) < 1e-6:
            continue                                # touching: either answer is defensible
        assert occ.convex_overlap(P, Q) == (t > 0)
        seen[t > 0] += 1
    assert min(seen.values()) >= 20
    A = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert occ.convex_overlap(A, A + [1, 0])                      # touching counts (docstring)
    # bounding boxes overlap, but the hypotenuse separates them
    assert not occ.convex_overlap([[0, 0], [2, 0], [0, 2]], [[2, 2], [1.1, 2], [2, 1.1]])


def _distance_to_square(pts, half):
    d = np.maximum(np.abs(pts) - half, 0.0)
    return np.linalg.norm(d, axis=1)


@pytest.mark.parametrize("side,r", [(10.0, 1.0), (4.0, 3.0), (30.0, 0.25)])
def test_grow_is_the_minkowski_sum_with_a_disc(side, r):
    S = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * side / 2
    G = occ.grow(S, r)
    assert occ.area(G) == pytest.approx(side ** 2 + 4 * side * r + np.pi * r ** 2, rel=0.02)
    # it holds the whole offset curve and reaches at most 2 % beyond it (docstring)
    a = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring = np.concatenate([np.sign(np.column_stack([np.cos(a), np.sin(a)])) * side / 2
                           + r * np.column_stack([np.cos(a), np.sin(a)])])
    assert _inside(G, ring, 1e-9).all()
    assert _distance_to_square(G, side / 2).max() <= 1.02 * r
    assert np.array_equal(occ.grow(S, 0.0), S)


def test_shrink_moves_every_edge_in():
    S = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * 5
    K = occ.shrink(S[::-1], 1.5)
    assert occ.area(K) == pytest.approx(7.0 ** 2)
    assert np.abs(K).max() == pytest.approx(3.5)
    # a triangle shrinks into a similar one about its incentre: inradius rho - d
    T = np.array([[0, 0], [8, 0], [1, 5]], float)
    rho = 2 * occ.area(T) / ConvexHull(T).area
    assert occ.area(occ.shrink(T, 0.4 * rho)) == pytest.approx(occ.area(T) * 0.6 ** 2, rel=1e-9)
    assert occ.shrink(T, 1.01 * rho).shape == (0, 2)


def test_shrink_a_polygon_with_a_short_edge():
    P = np.array([[0, 0], [100, 0], [100, 100], [0.01, 100], [0, 99.99]])
    # the corner's edge vanishes inwards: what is left is the square shrunk, 98 x 98
    assert occ.area(occ.shrink(P, 1.0)) == pytest.approx(98.0 ** 2, abs=1.0)


def _pinhole(X, K):
    """Camera-frame points (N, 3) (OpenCV: x right, y down, z forward) to pixels and depths."""
    q = X @ K.T
    return q[:, :2] / q[:, 2:], X[:, 2]


K_CAM = np.array([[820.0, 1.5, 331.0], [0.0, 805.0, 236.0], [0.0, 0.0, 1.0]])


def test_inverse_depth_plane_is_exact_for_a_plane_under_a_pinhole():
    rng = np.random.default_rng(5)
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        centre = np.array([*rng.uniform(-1, 1, 2), rng.uniform(4, 20)])
        a, b = np.linalg.svd(n[None])[2][1:]                     # the plane's own axes
        outline = centre + rng.uniform(-1, 1, (6, 1)) * a + rng.uniform(-1, 1, (6, 1)) * b
        if (outline[:, 2] < 0.5).any():
            continue
        px, z = _pinhole(outline, K_CAM)
        plane = occ.inverse_depth_plane(px, z)
        # n . X = n . centre on the plane and X = z K^-1 [u, v, 1]: 1/z = n^T K^-1 [u, v, 1] / (n . centre)
        expected = n @ np.linalg.inv(K_CAM) / (n @ centre)
        assert plane == pytest.approx(expected, rel=1e-9, abs=1e-12)
        fresh = centre + rng.uniform(-3, 3, (20, 1)) * a + rng.uniform(-3, 3, (20, 1)) * b
        fresh = fresh[fresh[:, 2] > 0.5]
        fp, fz = _pinhole(fresh, K_CAM)
        assert fp @ plane[:2] + plane[2] == pytest.approx(1 / fz, rel=1e-9)


def _quads(*corner_sets):
    px, z = zip(*[_pinhole(np.asarray(c, float), K_CAM) for c in corner_sets])
    return np.array(px), np.array(z)


def test_overlaps_orders_tilted_quads_where_centre_depths_mislead():
    # A: a long board receding from 2 to 30 m, 3.75 m deep where it crosses the optical axis;
    # B: a small card 6 m ahead, facing the camera. A hides B, yet A's centre is the farther
    board = [[-1, 0.4, 2], [1, 0.4, 2], [15, -6, 30], [-15, -6, 30]]
    card = [[-0.3, -0.3, 6], [0.3, -0.3, 6], [0.3, 0.3, 6], [-0.3, 0.3, 6]]
    px, z = _quads(board, card)
    assert z[0].mean() > z[1].mean()
    # the truth along B's central ray (0, 0, 1): A's plane y = 0.4 - 6.4 s, z = 2 + 28 s meets it at
    # y = 0, z = 3.75, before B
    assert 2 + 28 * (0.4 / 6.4) < 6
    fp = occ.Footprints.of_targets(px, z, [0.5, 0.5], ["board A", "card B"])
    over = occ.overlaps(fp)
    [on_b] = over[1]
    assert (on_b.obj, on_b.order) == (0, "front")
    assert on_b.covered == pytest.approx(1.0)
    assert occ.hidden_reason(fp, on_b) == "hidden by board A"
    [on_a] = over[0]
    assert (on_a.obj, on_a.order) == (1, "behind")
    assert on_a.covered == pytest.approx(occ.area(px[1]) / occ.area(px[0]))

    # the card moved half out of the board's image (to the left of its near edge): partly hidden
    shift = (px[0][:, 0].min() - px[1][:, 0].mean())
    shifted = [[x + shift * 6 / K_CAM[0, 0], y, w] for x, y, w in card]
    px2, z2 = _quads(board, shifted)
    on_b2 = [o for o in occ.overlaps(occ.Footprints.of_targets(px2, z2, [0.5, 0.5], ["A", "B"]))[1]]
    assert len(on_b2) == 1 and on_b2[0].order == "front"
    inside = occ.area(occ.clip(px2[1], occ.hull(px2[0])))
    assert on_b2[0].covered == pytest.approx(inside / occ.area(px2[1]))
    assert 0.2 < on_b2[0].covered < 0.8
    assert occ.hidden_reason(occ.Footprints.of_targets(px2, z2, [0.5, 0.5], ["A", "B"]), on_b2[0]) \
        == "partly hidden by A"


def test_overlaps_same_plane_and_error_bounds():
    # two cards on one tilted plane whose images overlap: neither is in front
    def on_plane(x0):
        return [[x0, -0.3, 5 + 0.2 * x0], [x0 + 0.6, -0.3, 5 + 0.2 * (x0 + 0.6)],
                [x0 + 0.6, 0.3, 5 + 0.2 * (x0 + 0.6)], [x0, 0.3, 5 + 0.2 * x0]]
    px, z = _quads(on_plane(-0.5), on_plane(0.0))
    assert occ.area(occ.clip(px[0], px[1])) > 0
    over = occ.overlaps(occ.Footprints.of_targets(px, z, [0.5, 0.5], ["A", "B"]))
    assert [o.order for o in over[0]] == ["same"] and [o.order for o in over[1]] == ["same"]
    # two images 1 px apart: listed (with nothing covered) only where the bounds reach across
    a = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float) + 100
    b = a + [11, 0]
    depth = np.full((2, 4), 5.0)
    near = occ.overlaps(occ.Footprints.of_targets([a, b], depth, [0.6, 0.6], ["A", "B"]))
    assert [(o.obj, o.covered) for o in near[0]] == [(1, 0.0)]
    assert occ.overlaps(occ.Footprints.of_targets([a, b], depth, [0.3, 0.3], ["A", "B"])) == [[], []]


# --------------------------------------------------------------------------- fixed failures
# Each is a field where the pipeline was measured to fail (found by this file's generator).
# On these renders a marker without masked neighbours was never off by more than 0.075 px
# (209 markers, 12 fields) and a masked one by 0.018 px in the median: 0.1 px is a failure.
MASKED_MAX_PX = 0.1


class _RoughFirstFit(CameraModel):
    """The check's camera model whose first fit (to the first pass's markers) bounds its
    predictions 50 times wider: too rough for the footprints to be reasoned with."""

    def predict(self, ids, uv):
        p = super().predict(ids, uv)
        if p is not None and len(ids) and not getattr(self, "fitted", False):
            self.fitted = True
            fp = dataclasses.replace(p.footprints, target_err_px=50 * p.footprints.target_err_px,
                                     object_err_px=50 * p.footprints.object_err_px, _planes={})
            return dataclasses.replace(p, err_px=50 * p.err_px, footprints=fp)
        return p


def test_occlusion_is_decided_where_the_first_prediction_is_rough():
    """Where the first pass's camera is too rough to reason with, the camera refitted to the
    aligned centres decides who hides whom (field 10: without that, markers 109, 135, 106
    and 235, partly hidden by 27, 30, 32 and 121, were used, up to 0.34 px off)."""
    sc, img = _field("aruco", 10)
    det = detect_aruco(img, sc.dictionary, sc.ids, _RoughFirstFit(sc))
    assert any(n.endswith("occlusion decided with the camera refitted to the aligned centres") for n in det.notes)
    assert not _used_behind_another(sc, det)
    assert _errors(sc, det, _truth(sc)).max() < ARUCO_MAX_PX
    _assert_every_unused_has_a_reason(sc, det)


def test_no_wrong_match_on_a_field_seen_to_the_horizon():
    """ArUco field 28 without the size limit (250 markers, tilt 53 deg, the approximation at
    the full tolerance): marker 30, cut by the frame's bottom edge, reads as id 17, 212 px
    from marker 17. The DLT of the first 34 matches (a nearly planar part of the field)
    bounded its predictions by 300 px in the median and let it in; the pose fit (7
    parameters) bounds them by 3.4 px and rejects it."""
    sc, det = _detected("aruco", 28, sizes_in_range=False)
    err = _errors(sc, det, _truth(sc))
    assert not [i for i, e in zip(det.ids, err) if e > WRONG_PX]


def _error_of(sc, det, marker):
    """|detected - true| px of one marker; 0 where it is not used (excluding it is a fix too)."""
    if marker not in det.ids:
        return 0.0
    return float(np.linalg.norm(det.uv[det.ids.index(marker)] - _truth(sc)[sc.ids.index(marker)]))


def test_markers_are_aligned_with_the_refitted_cameras_masks(monkeypatch):
    """Every used marker whose final plan masks neighbours was last aligned with that plan's
    masks, not the first pass's (made with its wider bound): field 1 without the size
    limit, where marker 28 was 0.29 px off with the first plan's masks, 0.077 px with the
    refitted camera's (it is now too small for masks: excluded with that reason)."""
    from dltlab.detect import aruco

    sc, img = _field("aruco", 1, sizes_in_range=False)
    plans, masks = [], {}
    orig_plans, orig_ecc = aruco.occlusion_plans, aruco.marker_centre_ecc

    def spy_plans(*args):
        plans.append(orig_plans(*args))
        return plans[-1]

    def spy_ecc(img_, d, marker_id, corners, cells, mask=None):
        masks[int(marker_id)] = mask
        return orig_ecc(img_, d, marker_id, corners, cells, mask)
    monkeypatch.setattr(aruco, "occlusion_plans", spy_plans)
    monkeypatch.setattr(aruco, "marker_centre_ecc", spy_ecc)
    det = detect_aruco(img, sc.dictionary, sc.ids, CameraModel(sc))
    assert len(plans) == 2
    first, final = plans
    changed = [i for i in det.ids if final[int(i)].zones and not final[int(i)].same(first[int(i)])]
    assert changed, "no marker's masks changed with the refit: the test shows nothing here"
    box = (0, 0, img.shape[1], img.shape[0])
    for i in changed:
        p = final[int(i)]
        want = polygon_mask(img.shape, p.zones, (0, 0), p.keep)
        assert np.array_equal(masks[int(i)](box), want), i
    assert 28 not in det.ids
    assert det.excluded[28].startswith("too small to be measured with its neighbours masked out")


def test_a_masked_small_marker_is_not_biased():
    """Field 9 without the size limit, marker 111 (16 x 43 px, cells of 2.7 px): masks grown
    by 2 px and the bound took one side's quiet zone and border edge, 0.22 px off;
    ``aruco.FOOTPRINT_BLUR_PX`` (1 px) leaves them, 0.065 px."""
    sc, det = _detected("aruco", 9, sizes_in_range=False)
    assert _error_of(sc, det, 111) < MASKED_MAX_PX


def test_the_overlay_marks_every_marker_not_used_where_the_camera_puts_it(tmp_path):
    """overlay.png (``check.overlay``) marks the excluded markers in orange at the camera's
    prediction (the camera of the markers found: coded targets have no gates to draw)."""
    from dltlab.check import overlay

    sc, img = _field("aruco", ARUCO_SEEDS[1])
    det, pred = detect_targets(sc, img)
    hidden = [i for i, why in det.excluded.items() if "hidden by" in why]
    assert hidden and pred is not None
    overlay.overlay(img, sc.ids, det, None, tmp_path / "overlay.png", pred, gated=False)
    bgr = cv2.imread(str(tmp_path / "overlay.png")).astype(int)
    orange = (bgr[..., 0] < 40) & (abs(bgr[..., 1] - 140) < 40) & (bgr[..., 2] > 200)
    for i in hidden:
        u, v = np.round(pred.uv[sc.ids.index(i)]).astype(int)
        assert orange[max(0, v - 8):v + 9, max(0, u - 8):u + 9].any(), i
