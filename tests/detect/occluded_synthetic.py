"""Synthetic renders of 3-D target fields where nearer targets hide farther ones (pure).

``render_scene`` draws a validated ``scene_file.Scene`` (ArUco markers or discs) as its
camera sees it, without Blender: every target is the projection of its 3-D outline
(``target_geometry``: the same frames and outlines Blender builds the objects from), and
occlusion is the painter's algorithm, targets drawn far to near by the depth of their
centre along the optical axis. Pixels as everywhere in the tests: u right, v down, the
first pixel's centre at 0; black background 0, white 1, float32.

``random_occluded_scene`` draws scene dicts whose targets lie on a regular grid *in the
ground*, on several heights, seen obliquely: unlike ``fields`` (laid out in image space,
so that nothing hides anything) they hide each other.
"""

import cv2
import numpy as np
from detect_synthetic import finish, marker_bits

from dltlab import target_geometry
from dltlab.core import Eop, Iop
from dltlab.core.collinearity import image_to_ground_ray
from dltlab.core.dlt import dlt_from_orientation
from dltlab.core.frames import pixel_to_comparator, project_to_pixels
from dltlab.core.rotation import frame_from_z
from dltlab.core.targets import disc_image_ellipses
from dltlab.errors import InputError
from dltlab.fields import back_project
from dltlab.target_geometry import QUIET_CELLS

DISC_POINTS = 64
SHIFT = 8                 # fillConvexPoly's fractional bits: vertices to 1/256 of a supersampled pixel
# fillConvexPoly (LINE_8) fills every pixel from round(left) to round(right) inclusive, which
# grows a polygon by half a (supersampled) pixel along its normal: 0.46-0.50 measured over
# edge angles 0-89 degrees (area excess / perimeter). Every polygon is moved in by that.
FILL_GROWTH_PX = 0.5
MIN_TARGETS, MAX_DRAWS = 12, 20     # a field smaller than this (trimmed to its sizes) is drawn again
RIM_REACH = 4.0                     # a field seen up to the horizon is cut this many distances away


# --------------------------------------------------------------------------- rendering

def _signed_area(P):
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _inset(P, d):
    """Convex polygon P (K, 2) with every edge moved inwards by ``d``; None where that
    turns it inside out (a polygon thinner than 2 d)."""
    a0 = _signed_area(P)
    if a0 == 0:
        return None
    e = np.roll(P, -1, axis=0) - P                         # edge k: P[k] -> P[k + 1]
    n = np.column_stack([-e[:, 1], e[:, 0]]) * np.sign(a0) / np.linalg.norm(e, axis=1)[:, None]
    base = P + d * n                                       # a point on each moved edge
    f, g = np.roll(e, 1, axis=0), e                        # edges k - 1 and k meet at vertex k
    p, q = np.roll(base, 1, axis=0), base
    den = f[:, 0] * g[:, 1] - f[:, 1] * g[:, 0]
    t = ((q - p)[:, 0] * g[:, 1] - (q - p)[:, 1] * g[:, 0]) / den
    out = p + t[:, None] * f
    return out if np.sign(_signed_area(out)) == np.sign(a0) and abs(_signed_area(out)) < abs(a0) else None


def _marker_polygons(dictionary, marker_id, extent):
    """[(value, (K, 2) local x, y)] for one marker, in drawing order: its outer square (white
    quiet zone), its black square, then its white cells merged into runs along each row.
    Local (x, y) is the marker frame's (x right, y up as the declared camera sees it);
    as Blender textures it (``blender.targets``: UV (0, 0) at local (-1/2, -1/2) of the
    outline, and the image's rows flipped into Blender's bottom-to-top order), pattern row
    0 is at the top (+y) and column 0 at the left (-x). (``scene_polygons`` takes the outer
    square from ``target_geometry.target_outlines``, the same square.)"""
    bits = marker_bits(marker_id, dictionary)
    cells = bits.shape[0]
    total = cells + 2 * QUIET_CELLS
    g = extent / total

    def rect(c0, r0, c1, r1):        # padded-grid columns c0..c1, rows r0..r1 (top to bottom)
        x0, x1 = -extent / 2 + c0 * g, -extent / 2 + c1 * g
        y0, y1 = extent / 2 - r1 * g, extent / 2 - r0 * g
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])

    polys = [(1.0, rect(0, 0, total, total)),
             (0.0, rect(QUIET_CELLS, QUIET_CELLS, total - QUIET_CELLS, total - QUIET_CELLS))]
    for r in range(cells):
        c = 0
        while c < cells:
            if bits[r, c]:
                c1 = c
                while c1 < cells and bits[r, c1]:
                    c1 += 1
                polys.append((1.0, rect(c + QUIET_CELLS, r + QUIET_CELLS, c1 + QUIET_CELLS, r + 1 + QUIET_CELLS)))
                c = c1
            else:
                c += 1
    return polys


def scene_polygons(sc):
    """Per target, [(value, (K, 3) ground polygon)] in drawing order (``render_scene``): a
    disc's 64-point circle, or a marker's outline (``target_geometry``: its quiet zone's outer
    square) and then its black square and white cells in its frame."""
    if sc.target_kind == "disc":
        return [[(1.0, q)] for q in target_geometry.target_outlines(sc, disc_points=DISC_POINTS)]
    if sc.target_kind != "aruco":
        raise ValueError(f"render_scene draws discs and ArUco markers, not {sc.target_kind!r}")
    frames = target_geometry.target_frames(sc)
    outlines = target_geometry.target_outlines(sc)
    extent = target_geometry.marker_extent(sc)
    return [[(1.0, outline)] + [(v, P + q @ F[:, :2].T) for v, q in _marker_polygons(sc.dictionary, pid, extent)[1:]]
            for pid, P, F, outline in zip(sc.ids, sc.points, frames, outlines)]


def render_scene(sc, iop=None, eop=None, supersample=4, blur=0.5):
    """The scene's targets as the camera (default the scene's own ``iop``, ``eop`` and
    ``dist``) sees them: a float32 image (H, W), targets far to near, each overwriting what
    lies behind it (module docstring). Drawn at ``supersample`` times the resolution,
    reduced by area and blurred by a Gaussian of ``blur`` px (the pixel filter). A target
    with a point behind the camera is not drawn. Edges run straight between projected
    corners: the image is exact for a camera without lens distortion only."""
    iop = sc.iop if iop is None else iop
    eop = sc.eop if eop is None else eop
    W, H, s = sc.width_px, sc.height_px, int(supersample)
    polys = scene_polygons(sc)
    flat = np.concatenate([q for target in polys for _, q in target])
    uv = project_to_pixels(flat, iop, eop, W, H, sc.pitch_mm, sc.dist).uv
    depth = -(sc.points - eop.centre) @ eop.R_image_to_ground[:, 2]
    canvas = np.zeros((H * s, W * s), np.float32)
    starts = np.cumsum([0] + [len(q) for target in polys for _, q in target])
    first = np.cumsum([0] + [len(t) for t in polys])
    for k in np.argsort(-depth, kind="stable"):
        pieces = range(first[k], first[k + 1])
        pix = [uv[starts[m]:starts[m + 1]] for m in pieces]
        if depth[k] <= 0 or not all(np.isfinite(p).all() for p in pix):
            continue
        for m, p in zip(pieces, pix):
            value = polys[k][m - first[k]][0]
            sub = _inset((p + 0.5) * s - 0.5, FILL_GROWTH_PX)     # pixel centres of the fine grid
            if sub is None:
                continue
            cv2.fillConvexPoly(canvas, np.round(sub * (1 << SHIFT)).astype(np.int32), value, cv2.LINE_8, SHIFT)
    img = cv2.resize(canvas, (W, H), interpolation=cv2.INTER_AREA) if s > 1 else canvas
    return finish(img, blur)


# --------------------------------------------------------------------------- scenes

def _frame_outline(W, H, margin, per_edge=16):
    """(4 per_edge, 2) pixels around the frame inset by ``margin`` of its size."""
    u0, u1 = margin * W - 0.5, (1 - margin) * W - 0.5
    v0, v1 = margin * H - 0.5, (1 - margin) * H - 0.5
    t = np.arange(per_edge) / per_edge
    c = np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]])
    return np.concatenate([c[k] + t[:, None] * (c[(k + 1) % 4] - c[k]) for k in range(4)])


def _rim(W, H, Z, iop, eop, pitch, D):
    """(K, 2) where the rays around the frame (less a margin) meet the level Z; where some
    miss it (beyond the horizon) only those that meet it within RIM_REACH x D."""
    uv = _frame_outline(W, H, 0.04)
    try:
        return back_project(uv, Z, iop, eop, W, H, pitch)[:, :2]
    except InputError:
        xy = pixel_to_comparator(uv, W, H, pitch)
        origin, d = image_to_ground_ray(xy, iop, eop)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (Z - origin[2]) / d[:, 2]
        X = origin + t[:, None] * d
        ok = (t > 0) & (np.linalg.norm(X[:, :2] - origin[:2], axis=1) < RIM_REACH * D)
        return X[ok, :2]


def random_occluded_scene(rng, kind, width=960, height=640, sizes_in_range=True):
    """A scene dict (``scene_file.validate`` takes it) of ``kind`` "aruco" or "disc": targets
    on a regular grid in the ground, aligned with the targets' frames (so that on one level
    they never overlap), each at one of 3-5 heights, all facing up, seen from a camera
    tilted 0-60 degrees from the vertical whose frame the field's image fills; cx != cy,
    a small principal-point offset, no skew. Markers are 22-60 px across (their black
    square at the field's centre, square-on), discs 8-25 px; with ``sizes_in_range`` the
    targets whose image (its major axis) is outside that range are left out, else the grid
    fills the frame whatever the size of its far targets. The approximation is at the
    full tolerance in all three errors at once (3 deg, 5 % of the distance, 2 % in c) in
    about a third of the scenes, otherwise drawn uniformly up to it."""
    if kind not in ("aruco", "disc"):
        raise ValueError(f"kind must be 'aruco' or 'disc'; got {kind!r}")
    for _ in range(MAX_DRAWS):
        data = _draw(rng, kind, int(width), int(height), sizes_in_range)
        z = {p["Z"] for p in data["targets"]["points"]}
        if len(data["targets"]["points"]) >= MIN_TARGETS and len(z) >= 2:   # a 3-D field (the DLT)
            return data
    raise ValueError(f"no field of {MIN_TARGETS} targets on two levels in {MAX_DRAWS} draws")


def _draw(rng, kind, W, H, sizes_in_range):
    pitch = float(rng.uniform(0.004, 0.01))
    fov = np.radians(rng.uniform(40, 65))
    c = 0.5 * W * pitch / np.tan(fov / 2)
    cy = c * float(rng.choice([-1.0, 1.0]) * rng.uniform(0.002, 0.01) + 1.0)
    iop = Iop(float(rng.uniform(-0.03, 0.03) * W * pitch), float(rng.uniform(-0.03, 0.03) * H * pitch), c, cy, 0.0)
    tilt = float(rng.uniform(0, 60))
    D = float(rng.uniform(20, 60))
    eop = Eop.from_degrees(0.0, -D * np.sin(np.radians(tilt)), D * np.cos(np.radians(tilt)),
                           tilt, float(rng.uniform(-5, 5)), float(rng.uniform(-180, 180)))
    f_px = c / pitch
    n_levels = int(rng.integers(3, 6))
    if kind == "aruco":
        cells = target_geometry.marker_cells("DICT_4X4_250")
        per_size = (cells + 2 * QUIET_CELLS) / cells            # outline over black square
        n_wanted, size_px, gap = rng.integers(50, 141), (22.0, 60.0), rng.uniform(1.15, 1.6)
    else:
        per_size = 1.0
        n_wanted, size_px, gap = rng.integers(60, 181), (8.0, 25.0), rng.uniform(1.6, 3.0)
    # the grid's axes: the targets' own frame (all face up, so all share it: target_geometry)
    up = eop.R_image_to_ground[:, 1]
    F = frame_from_z([0.0, 0.0, 1.0], up)
    ax, ay = F[:2, 0], F[:2, 1]
    # the ground the frame (less a margin) covers at the lowest level, in the grid's axes
    rim = _rim(W, H, 0.0, iop, eop, pitch, D)
    a, b = rim @ ax, rim @ ay
    area = abs(0.5 * float(np.dot(a, np.roll(b, -1)) - np.dot(b, np.roll(a, -1))))
    spacing = np.sqrt(area / n_wanted)
    size = spacing / gap / per_size
    size = float(np.clip(size * f_px / D, *size_px)) * D / f_px
    spacing = size * per_size * gap
    heights = np.linspace(0.0, float(rng.uniform(0.6, 2.0)) * spacing, n_levels)
    # the grid spans what the frame covers on the lowest and the highest level
    top = _rim(W, H, heights[-1], iop, eop, pitch, D)
    a, b = np.concatenate([a, top @ ax]), np.concatenate([b, top @ ay])
    ia = np.arange(np.floor(a.min() / spacing), np.ceil(a.max() / spacing) + 1)
    ib = np.arange(np.floor(b.min() / spacing), np.ceil(b.max() / spacing) + 1)
    ga, gb = np.meshgrid(ia * spacing, ib * spacing)
    xy = ga.ravel()[:, None] * ax + gb.ravel()[:, None] * ay
    Z = heights[rng.integers(n_levels, size=len(xy))]
    X = np.column_stack([xy, Z])
    # keep the points the camera sees inside the frame's margin, at their own height
    uv = project_to_pixels(X, iop, eop, W, H, pitch).uv
    m = 0.03
    inside = np.isfinite(uv).all(axis=1) & (uv[:, 0] > m * W) & (uv[:, 0] < (1 - m) * W - 1) \
        & (uv[:, 1] > m * H) & (uv[:, 1] < (1 - m) * H - 1)
    X = X[inside]
    if sizes_in_range:
        # on an oblique view the far side of a frame-filling grid images far smaller (markers of
        # a pixel or two at 60 degrees): only the targets whose image is as large as asked
        _, axes = disc_image_ellipses(dlt_from_orientation(iop, eop), X, np.tile([0.0, 0.0, 1.0], (len(X), 1)),
                                      size / 2)
        across = 2 * axes[:, 0] / pitch
        X = X[(across >= size_px[0]) & (across <= size_px[1])]
    if kind == "aruco" and len(X) > 250:            # DICT_4X4_250's ids
        X = X[np.sort(rng.choice(len(X), 250, replace=False))]
    ids = rng.permutation(250)[:len(X)] if kind == "aruco" else np.arange(len(X))
    full = rng.random() < 1 / 3
    approx = {"angle_deg": 3.0, "position": 0.05 * D, "focal_fraction": 0.02} if full else \
        {"angle_deg": float(rng.uniform(0, 3)), "position": float(rng.uniform(0, 0.05)) * D,
         "focal_fraction": float(rng.uniform(0, 0.02))}
    approx["seed"] = int(rng.integers(0, 2 ** 31))
    data = {
        "name": f"occluded-{kind}",
        "camera": {"xp_mm": iop.xp, "yp_mm": iop.yp, "cx_mm": iop.cx, "cy_mm": iop.cy, "alpha_rad": 0.0,
                   "X0": eop.X0, "Y0": eop.Y0, "Z0": eop.Z0, "omega_deg": float(np.degrees(eop.omega_rad)),
                   "phi_deg": float(np.degrees(eop.phi_rad)), "kappa_deg": float(np.degrees(eop.kappa_rad)),
                   "width_px": W, "height_px": H, "pixel_pitch_mm": pitch},
        "targets": {"kind": kind, "size": size, "normal": [0.0, 0.0, 1.0],
                    "points": [{"id": int(i), "X": float(p[0]), "Y": float(p[1]), "Z": float(p[2])}
                               for i, p in zip(ids, X)]},
        "render": {"engine": "CYCLES", "seed": 0},
        "approximate": approx,
    }
    if kind == "aruco":
        data["targets"]["dictionary"] = "DICT_4X4_250"
    return data
