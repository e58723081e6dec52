"""ArUco markers: ids from OpenCV, the centre by whole-pattern alignment (pure).

``cv2.aruco.ArucoDetector`` finds the markers and their ids. Its corners are the outer
corners of the black square, and they are biased by a few tenths of a pixel, so the
target point is found in two further steps:
  1. each of the black square's four outer edges is refitted as a straight line through
     sub-pixel step positions along its normal (``edges.step_edges``: the area under the
     step, which a symmetric pixel filter leaves on the edge); the lines meet at the
     corners;
  2. from those corners, the whole ideal marker pattern (every cell edge, the quiet zone
     and one cell of the black background around it) is aligned to the image with
     ``cv2.findTransformECC`` (homography); the target point is the image of the
     pattern's centre. Where ECC does not converge near the corners, the intersection of
     the edge-fitted corners' diagonals is used (exact under perspective, but it uses only
     the four outer edges, so a noisy render moves it more),
     and the report's notes say so; where the edges could not be fitted either, the
     marker is excluded (OpenCV's corners alone are off by tenths of a pixel).
The accuracy of the whole is measured by ``benchmarks/accuracy.py`` (closerange-aruco).
With a camera model (``dltlab check``), the markers are checked against it: an id read
farther from its predicted centre than the prediction's reach is a misread (a contour
inside or around another marker) and ignored there; a marker the first pass missed is
looked for in a crop around its prediction, upscaled so that small markers decode; the
robust refit of all centres (``check.observe``) excludes its outliers; and a marker still
not found is excluded with its reason where the prediction puts it outside the frame, on
its edge, not imaged, below MIN_DECODED_SIDE_PX (the limit measured by
``benchmarks/aruco_min_size.py``) or below the frame's contrast, and is missing, with what
the detector had near its prediction, otherwise. An id seen at two places is
*duplicated* and dropped.

Who hides whom: where the model's predictions carry footprints (``occlusion``) tight
enough to reason with, ``occlusion_plans`` decides it for every expected marker, found or
not: a marker a nearer one partly covers is excluded, the marker in front is aligned with
the images of its neighbours (behind it or beside it) masked out of its window, and this
is decided again with the camera refitted to the aligned centres. Without them (no model,
or a camera too rough), a marker is excluded when another marker's square reaches its
edge profiles or another's quiet zone overlaps its square (one hides part of the other,
which cannot be told without depths), or the frame edge cuts its quiet zone; these tests
are made on OpenCV's corners and again on the edge-fitted ones, and a neighbour that
reaches only the rest of the refinement window (the ECC template: the square, the quiet
zone and one cell of background) is masked out, placed from its edge-fitted corners,
since inside the window it biases the centre by tenths of a pixel. Either way a marker
whose fitted edges are bent (their step positions off their lines by EDGE_BENT_FACTOR
times the frame's median marker) is excluded.

Printed markers (``black_surround`` False: matte prints on a lit, textured background) are
aligned within their quiet zone alone, and one whose quiet zone is unevenly lit lies partly
in a shadow and is excluded with that reason (``_Measure._align_printed``).
"""

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..target_geometry import QUIET_CELLS
from .align import align_homography, apply
from .correspondence import NOT_IMAGED, Model
from .detections import Detections
from .edges import fit_line, intersect_lines, sample_profiles, step_edges
from .occlusion import convex_overlap, frame_reason, grow, hidden_reason, overlaps, shrink

MIN_EDGE_PX = 8            # a marker edge shorter than this gives too few profiles to fit
EDGE_SPAN = (0.1, 0.9)     # profiles along the middle 80 % of an edge: the corners are blurred
PROFILES_PER_PX = 0.8      # one profile per pixel of that middle part
MIN_PROFILES = 8
# an edge's step positions off their fitted line (RMS) by more than EDGE_BENT_FACTOR times the
# frame's median marker, and more than EDGE_MAX_RMS_PX, are bent by something else in the image:
# edges a neighbour reaches gave 0.10-0.37 px (synthetic, markers 1.3 sides apart); clean edges
# on renders up to 0.062 px (16 samples) and 0.073 px (a random 64-marker field at the default
# sampling, where a floor of 0.02 px excluded 17 good markers)
EDGE_MAX_RMS_PX = 0.09
EDGE_BENT_FACTOR = 2.5
EDGE_REACH_CELLS = 0.6     # profile half-length: inside the border cell and the quiet zone
PROFILE_STEP_PX = 0.05     # sampling step along a profile
TEMPLATE_CELL_PX = 8       # ECC template pixels per marker cell
ECC_ITERATIONS = 10        # started from the edge-fitted corners ECC converges in a few steps (benchmarks/accuracy.py)
ECC_EPS = 1e-6
ECC_MAX_SHIFT = 0.1        # of the marker's diagonal: a centre further from the corners' is refused
NESTED_CANDIDATE_DIST = 0.25  # of the marker's diagonal: candidates of one id closer than this are one marker
# OpenCV's default, of the image's larger side. 0.015 found more 12-14 px markers on oblique
# fields, but lost one of closerange-aruco's 120 (an interplay with the candidate filters)
MIN_MARKER_PERIMETER_RATE = 0.03
# cell sampling for decoding: 8 px per cell (OpenCV's 4) reads 15-17 px markers better and stops
# a white-cell contour inside 80-96 px markers decoding as id 190 (benchmarks/aruco_min_size.py)
PERSPECTIVE_PX_PER_CELL = 8
SECOND_PASS_PAD = 0.5           # a second-pass crop: the rejected candidate's box and half its size around
TILE_MARKERS = 2.5              # second-pass tiles: about this many marker sides across, half overlapping
MIN_TILE_PX = 128
SECOND_PASS_SIDE_PX = 48        # a predicted crop is upscaled until the marker's side is about this
MAX_UPSCALE = 6
SECOND_PASS_PERIMETER = (0.5, 2.0)  # candidates' perimeters, of the predicted marker's
# the black square's narrowest image width from which every id is read when a camera predicts
# it: benchmarks/aruco_min_size.py, section 7, measures 11 px square-on and 10 px at 60 degrees
# (12 px square-on in its --quick run, one marker of 250 missed at 11); a missed marker
# predicted narrower (its inscribed circle's minor axis) is excluded as too small
MIN_DECODED_SIDE_PX = 12.0
MIN_MARKER_DISTANCE_RATE = 0.01  # OpenCV 4.11 default 0.125 drops small markers next to a nested candidate


WINDOW_EXTRA_CELLS = 2 * QUIET_CELLS + 2   # the ECC window: the quiet zone and one black cell on each side
MASK_MARGIN_PX = 2.0             # a masked neighbour's blur reaches this far beyond its edge
# ... where the neighbour is placed by the camera's footprints, which carry their own error
# bound: the pixel filter's reach (Cycles' is 1.5 px wide), rounded up. 2 px took a small
# marker's quiet zone and border edge on one side and biased it by tenths of a pixel
# (tests/detect/test_occlusion_fields.py::test_a_masked_small_marker_is_not_biased)
FOOTPRINT_BLUR_PX = 1.0
# a marker whose window needs masks, with narrower cells than this, is biased by them: the masks
# take a margin of a cell or more from its edges (benchmarks/occlusion_masks.py: masked markers
# with 1.5-2 px cells 0.043 px off in the median, 2.5-3 px 0.020, unmasked ones 0.010-0.024 at any size)
MIN_MASKED_CELL_PX = 2.5
BLUR_CELLS = 0.2                 # ... and a neighbour's square this far (in cells, both sides together)
# a marker not found whose predicted image spans less of the full scale than this (5th to 95th
# percentile; an emissive marker spans all of it) is below the frame's contrast
MIN_CONTRAST = 0.15
# a printed marker (``black_surround`` False) whose quiet zone has pixels darker than this share
# of its bright ones (5th against 95th percentile) lies partly in a shadow: one light leaves a
# matte white uniform, and the alignment models one gain and offset over its window (a shadow
# across an eighth of a marker moved it by 0.37 px, tests/blender/test_printed.py)
SHADOW_RATIO = 0.5
SHADOW_EDGE_MARGIN_PX = 1.0   # the quiet zone's pixels tested keep clear of its edges by the pixel filter's reach


def grown(corners, cells, extra_cells):
    """The marker's black square (4, 2) grown about its centre by ``extra_cells`` cells in
    all (half on each side)."""
    c = corners.mean(axis=0)
    return c + (corners - c) * (cells + extra_cells) / cells


def neighbours(quads, cells, shape):
    """For each marker: (why it is excluded, or None; the neighbours to mask in its ECC
    window, whether or not it is excluded). A neighbour's black square that reaches this
    marker's edge profiles (its white quiet zone looks like this marker's own there), a
    neighbour's quiet zone that overlaps its square (one hides part of the other), or a
    frame edge that cuts its quiet zone, excludes it: its corners would be biased. A
    neighbour, quiet zone included, that reaches only the window's outer ring is masked
    out of the alignment. Only pairs whose windows' bounding circles meet are tested."""
    H, W = shape
    ids = list(quads)
    position = {j: k for k, j in enumerate(ids)}
    zones = {j: grown(quads[j], cells, 2 * QUIET_CELLS) for j in ids}
    blurred = {j: grown(quads[j], cells, BLUR_CELLS) for j in ids}
    wins = {j: grown(quads[j], cells, WINDOW_EXTRA_CELLS) for j in ids}
    centres = np.array([quads[j].mean(axis=0) for j in ids]).reshape(-1, 2)
    reach = np.array([np.linalg.norm(wins[j] - c, axis=1).max() for j, c in zip(ids, centres)])
    near = {j: [] for j in ids}
    if len(ids) > 1:
        for a, b in cKDTree(centres).query_pairs(float(2 * reach.max())):
            if np.linalg.norm(centres[a] - centres[b]) <= reach[a] + reach[b]:
                near[ids[a]].append(ids[b])
                near[ids[b]].append(ids[a])
    out = {}
    for i in ids:
        q = quads[i]
        others = sorted(near[i], key=position.get)
        mask = [zones[j] for j in others if convex_overlap(wins[i], zones[j])]
        z = zones[i]    # the window's outer ring is black background, as the frame's outside reads
        if z.min() < 0 or z[:, 0].max() > W - 1 or z[:, 1].max() > H - 1:
            out[i] = ("its quiet zone is cut by the frame edge", mask)
            continue
        edge_zone = grown(q, cells, 2 * EDGE_REACH_CELLS)
        hit = [j for j in others if convex_overlap(edge_zone, blurred[j])]
        # two images closer than their quiet zones: one marker hides part of the other (at
        # another depth), or the layout has no quiet zone there; either way both are off
        over = [j for j in others if convex_overlap(blurred[i], zones[j])]
        why = (f"marker {hit[0]} overlaps its edges" if hit else
               f"marker {over[0]}'s quiet zone overlaps its square (one hides part of the other)" if over else None)
        out[i] = (why, mask)
    return out


def neighbour_mask(shape, zones, offset=(0, 0)):
    """A mask (uint8, 255 valid) of ``shape`` with the zones (each (4, 2), image pixels) and a
    blur margin off; its pixel (0, 0) is the image's pixel ``offset`` (x, y)."""
    mask = np.full(shape, 255, np.uint8)
    for z in zones:
        z = z - np.asarray(offset, float)
        c = z.mean(axis=0)
        d = z - c
        z = c + d * (1 + MASK_MARGIN_PX / np.linalg.norm(d, axis=1, keepdims=True))
        cv2.fillConvexPoly(mask, np.round(z).astype(np.int32), 0)
    return mask


def _edge_points(img, corners, cells):
    """Per edge k (corners k -> k+1), the sub-pixel step positions (P, 2) along its normal,
    one profile per pixel of edge length over its middle 80 %; None where an edge is too
    short or fewer than half its profiles show a clear step."""
    centre = corners.mean(axis=0)
    out = []
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        t = b - a
        length = float(np.linalg.norm(t))
        if length < MIN_EDGE_PX:
            return None
        t /= length
        n = np.array([t[1], -t[0]])
        if n @ (0.5 * (a + b) - centre) < 0:
            n = -n                                   # outwards: black border -> white quiet zone
        reach = EDGE_REACH_CELLS * length / cells
        offs = np.arange(-reach, reach + 1e-9, PROFILE_STEP_PX)
        along = np.linspace(*EDGE_SPAN, max(MIN_PROFILES, int(PROFILES_PER_PX * length)))
        base = a[None] + along[:, None] * (b - a)[None]                 # (P, 2)
        x = step_edges(sample_profiles(img, base, n, offs), PROFILE_STEP_PX)
        good = np.isfinite(x)
        if good.sum() < len(x) // 2:                 # at least half need a clear step
            return None
        out.append(base[good] + (x[good] - reach)[:, None] * n[None])
    return out


def _corners_from_lines(lines):
    out = []
    for k in range(4):
        corner = intersect_lines(*lines[k - 1], *lines[k])
        if corner is None:
            return None
        out.append(corner)
    return np.array(out)


def refine_marker_corners(img, corners, cells):
    """Corners (4, 2) of a marker's black square from straight-line fits of its 4 edges
    (``_edge_points``), or None."""
    pts = _edge_points(img, corners, cells)
    return None if pts is None else _corners_from_lines([fit_line(p) for p in pts])


def edge_straightness(img, corners, cells):
    """The largest RMS distance (px) of an edge's step positions from their fitted line,
    with the profiles placed from ``corners`` (the refined ones): a clean edge is straight
    to a few thousandths of a pixel; a neighbour or occluder that reaches the profiles
    bends it. None where the edges cannot be sampled."""
    pts = _edge_points(img, corners, cells)
    if pts is None:
        return None
    worst = 0.0
    for p in pts:
        m, d = fit_line(p)
        worst = max(worst, float(np.sqrt(np.mean(((p - m) @ np.array([-d[1], d[0]])) ** 2))))
    return worst


def marker_centre_ecc(img, dictionary, marker_id, corners, cells, mask=None):
    """The marker's centre from aligning its whole ideal pattern (every cell edge, not
    only the outer four) to the image: cv2.findTransformECC with a homography, started
    from ``corners`` (4, 2); image pixels where ``mask`` is 0 are left out. Returns (2,) px
    or None if it does not converge nearby."""
    got = marker_alignment_ecc(img, dictionary, marker_id, corners, cells, mask)
    return None if got is None else got[0]


def marker_alignment_ecc(img, dictionary, marker_id, corners, cells, mask=None):
    """``marker_centre_ecc``'s alignment: (its centre (2,), the black square's corners
    (4, 2) under the aligned homography), or None."""
    k = TEMPLATE_CELL_PX
    pattern = cv2.aruco.generateImageMarker(dictionary, int(marker_id), cells * k, borderBits=1)
    T = np.pad(pattern, k, constant_values=255).astype(np.float32) / 255.0
    # One cell of the black background around the white quiet zone: without it the
    # template's outer ring (white) meets the image's blurred quiet-zone edge, which
    # biases the centre.
    T = np.pad(T, k, constant_values=0.0)
    n = T.shape[0]
    b = 2 * k  # the black square's corners, in template pixels (centres at integers: - 0.5)
    src = np.array([[b, b], [n - b, b], [n - b, n - b], [b, n - b]], np.float32) - 0.5
    H0 = cv2.getPerspectiveTransform(src, corners.astype(np.float32)).astype(np.float32)
    H = align_homography(T, img, H0, ECC_ITERATIONS, ECC_EPS, mask)
    if H is None:
        return None
    centre = apply(H, (n - 1) / 2, (n - 1) / 2)
    if not np.all(np.isfinite(centre)) or np.linalg.norm(centre - corners.mean(axis=0)) > ECC_MAX_SHIFT * \
            np.linalg.norm(corners[0] - corners[2]):
        return None
    return centre, np.array([apply(H, x, y) for x, y in src])


def centre_from_diagonals(c):
    """Intersection of the diagonals c0-c2 and c1-c3 of a quadrilateral (4, 2), or None.
    (Cramer's rule on the two diagonals, whose lengths are the marker's: a threshold
    relative to them, unlike ``edges.intersect_lines``' unit directions.)"""
    p, r = c[0], c[2] - c[0]
    q, s = c[1], c[3] - c[1]
    den = r[0] * s[1] - r[1] * s[0]
    if abs(den) < 1e-12:
        return None
    t = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / den
    return p + t * r


def _tile_crops(rejected, found_corners, shape, params):
    """Crops (x0, y0, x1, y1, scale, min_perimeter_px, max_perimeter_px, wanted) for a
    second pass without a camera model (``wanted`` None: any missing id is taken): around
    every candidate the first pass rejected, and overlapping tiles of about TILE_MARKERS
    marker sides (at least MIN_TILE_PX) over the whole frame, at the first pass's scale and
    perimeter limits (``params``, the first pass's detector parameters)."""
    H, W = shape
    limits = (params.minMarkerPerimeterRate * max(H, W), params.maxMarkerPerimeterRate * max(H, W))
    boxes = []
    for cand in rejected or ():
        q = cand.reshape(4, 2)
        lo, hi = q.min(axis=0), q.max(axis=0)
        pad = SECOND_PASS_PAD * (hi - lo).max() + 2
        boxes.append((*np.maximum(lo - pad, 0).astype(int), *(np.minimum(hi + pad, [W - 1, H - 1]) + 1).astype(int),
                      1, *limits, None))
    sides = [np.linalg.norm(c.reshape(4, 2)[0] - c.reshape(4, 2)[1]) for c in found_corners]
    tile = int(max(MIN_TILE_PX, TILE_MARKERS * (np.median(sides) if sides else 0)))
    step = tile // 2
    for y0 in range(0, max(1, H - step), step):
        for x0 in range(0, max(1, W - step), step):
            boxes.append((x0, y0, min(W, x0 + tile), min(H, y0 + tile), 1, *limits, None))
    return boxes


def _predicted_crops(pred, index, missing, shape):
    """One crop per missing marker whose predicted centre lies in the frame: its predicted
    image (quiet zone included) grown by the prediction's error bound, upscaled until the
    marker's predicted side is about SECOND_PASS_SIDE_PX (at most MAX_UPSCALE times; OpenCV
    samples a cell from a few pixels, so a 10 px marker reads after upscaling but not
    before), with perimeter limits around the predicted one. ``wanted`` is (id, predicted
    centre, reach px): only that id, read within that reach, is taken from the crop."""
    H, W = shape
    boxes = []
    for i in sorted(missing):
        k = index[i]
        uv, err = pred.uv[k], float(pred.err_px[k])
        side = 2.0 * float(pred.radius_px[k])
        if not (np.all(np.isfinite(uv)) and np.isfinite(err) and side > 0):
            continue
        if uv[0] < -0.5 or uv[1] < -0.5 or uv[0] > W - 0.5 or uv[1] > H - 0.5:
            continue
        half = err + side
        lo = np.maximum(np.floor(uv - half), 0).astype(int)
        hi = np.minimum(np.ceil(uv + half) + 1, [W, H]).astype(int)
        scale = int(np.clip(np.ceil(SECOND_PASS_SIDE_PX / side), 1, MAX_UPSCALE))
        perimeter = 4.0 * side
        boxes.append((lo[0], lo[1], hi[0], hi[1], scale,
                      SECOND_PASS_PERIMETER[0] * perimeter, SECOND_PASS_PERIMETER[1] * perimeter,
                      (i, uv, err + side / 2)))
    return boxes


def _second_pass(img8, d, params, crops, missing):
    """[(corners (1, 4, 2) px, id)] of ``missing`` markers found in ``crops`` (see
    ``_tile_crops``, ``_predicted_crops``). In a crowded frame OpenCV 4.11 stops examining
    its tree of nested candidate contours after about depth 2, so a marker whose readable
    square lies deeper is never decoded (``benchmarks/aruco_min_size.py``); in a crop with
    fewer markers it is."""
    missing = set(missing)
    out = []
    for x0, y0, x1, y1, scale, min_perimeter_px, max_perimeter_px, wanted in crops:
        if not missing:
            break
        if wanted is not None and wanted[0] not in missing:
            continue
        crop = img8[y0:y1, x0:x1]
        if min(crop.shape) < 8:
            continue
        if scale > 1:
            crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
        p = cv2.aruco.DetectorParameters()
        for name in ("cornerRefinementMethod", "minMarkerDistanceRate", "perspectiveRemovePixelPerCell"):
            setattr(p, name, getattr(params, name))
        p.minMarkerPerimeterRate = scale * min_perimeter_px / max(crop.shape)
        p.maxMarkerPerimeterRate = max(p.minMarkerPerimeterRate, scale * max_perimeter_px / max(crop.shape))
        cs, ids, _ = cv2.aruco.ArucoDetector(d, p).detectMarkers(crop)
        for c, i in zip(cs, [] if ids is None else ids.ravel()):
            # an upscaled pixel centre j lies at (j + 0.5) / scale - 0.5 in the crop
            c = (c + 0.5) / scale - 0.5 + np.array([x0, y0], np.float32)
            if int(i) not in missing or (wanted is not None and (
                    int(i) != wanted[0] or np.linalg.norm(c.reshape(4, 2).mean(axis=0) - wanted[1]) > wanted[2])):
                continue    # with a prediction, another id read in the crop may be a misread
            missing.discard(int(i))
            out.append((c, int(i)))
    return out


def _first_prediction(model, corners, found, index):
    """The model's prediction from the first pass's markers (an id seen once, its centre
    from the raw corners' diagonals), or from the approximate camera where they are too
    few to fit."""
    seen = {}
    for c, i in zip(corners, found):
        seen.setdefault(i, []).append(c.reshape(4, 2).astype(np.float64))
    ids, uv = [], []
    for i, cands in seen.items():
        centre = centre_from_diagonals(cands[0]) if len(cands) == 1 and i in index else None
        if centre is not None:
            ids.append(i)
            uv.append(centre)
    pred = model.predict(ids, np.array(uv).reshape(-1, 2)) if len(ids) >= model.min_matches else None
    return pred if pred is not None else model.predict([], np.zeros((0, 2)))


def _near_prediction(corners, found, pred, index):
    """The candidates whose centre lies within the prediction's reach of their id's
    predicted centre (its error bound and half the marker's side), and the ids of those
    that do not (misreads: a contour inside or around a marker decoded as another id)."""
    kept_c, kept_i, misread = [], [], []
    for c, i in zip(corners, found):
        k = index.get(i)
        if k is None:
            kept_c.append(c)        # not in the scene: noted as a stray below
            kept_i.append(i)
            continue
        reach = pred.err_px[k] + pred.radius_px[k]
        if np.linalg.norm(c.reshape(4, 2).mean(axis=0) - pred.uv[k]) <= reach:   # NaN (behind): False
            kept_c.append(c)
            kept_i.append(i)
        else:
            misread.append(i)
    return kept_c, kept_i, sorted(set(misread))


def _why_not_seen(pred, k, shape, cells):
    """Why a marker the detector did not find could not be found, from its prediction
    (behind the camera, outside the frame or cut by it, quiet zone included, or smaller than
    MIN_DECODED_SIDE_PX), or None: then it is missing."""
    H, W = shape
    uv = pred.uv[k]
    if not np.all(np.isfinite(uv)):
        return NOT_IMAGED
    reach = np.sqrt(2.0) * pred.radius_px[k] * (cells + 2 * QUIET_CELLS) / cells
    if uv[0] + reach < -0.5 or uv[1] + reach < -0.5 or uv[0] - reach > W - 0.5 or uv[1] - reach > H - 0.5:
        return "outside the frame"
    if uv[0] - reach < -0.5 or uv[1] - reach < -0.5 or uv[0] + reach > W - 0.5 or uv[1] + reach > H - 0.5:
        return "cut by the frame edge"
    # the inscribed circle's minor axis: the square's narrowest width, its side where the
    # foreshortening runs along the marker's axes
    narrow = 2.0 * float(pred.minor_px[k])
    if narrow < MIN_DECODED_SIDE_PX:
        return (f"too small to decode: {narrow:.1f} px across at its narrowest, below the "
                f"{MIN_DECODED_SIDE_PX:g} px from which every id is read")
    return None


@dataclass(frozen=True, eq=False)
class Plan:
    """What the camera's footprints say of one marker: why it is not used (None: it is),
    the polygons (px, already grown) to mask out of its alignment window, the part of its
    own footprint to keep valid inside them, and the masked objects' indices."""

    why: str | None
    zones: tuple = ()
    keep: np.ndarray | None = None
    masked: frozenset = frozenset()

    def key(self):
        """What the alignment depends on: the reason, and the masks to 0.1 px."""
        return (self.why, tuple(tuple(np.round(z, 1).ravel()) for z in self.zones),
                None if self.keep is None else tuple(np.round(self.keep, 1).ravel()))

    def same(self, other) -> bool:
        return self.key() == other.key()


def _footprints_usable(pred) -> bool:
    """Whether ``pred``'s footprints are good enough to reason with: a camera whose error
    bounds are within half the markers' narrowest side, in the median (the approximate
    camera's, tens of pixels off, would call every neighbour an occluder). A wide bound
    excludes more markers than need be, never fewer: each overlap test takes it in."""
    if pred is None or pred.footprints is None:
        return False
    ok = np.isfinite(pred.uv[:, 0]) & np.isfinite(pred.err_px) & (pred.minor_px > 0)
    if not ok.any():
        return False
    return float(np.median(pred.err_px[ok])) <= float(np.median(pred.minor_px[ok]))


def _scaled(P, c, factor):
    return c + (P - c) * factor


def occlusion_plans(pred, ids_expected, cells, shape) -> dict:
    """Plan per expected marker from the camera's footprints (``occlusion``), whether or not
    it was detected (module docstring):

    * not imaged, outside the frame, or its quiet zone cut by the frame edge: not used;
    * another marker's image overlaps its footprint (black square and quiet zone): where
      that one is nearer, it is hidden or partly hidden by it; at its depth, both are off;
    * a nearer marker whose image only comes within the two predictions' bounds of its
      footprint may reach over its quiet zone, no farther than the bounds: where they are
      wider than its quiet zone it may be partly hidden and is not used, otherwise that
      marker is masked like the ones beside it;
    * a marker behind it or beside it whose image comes into its alignment window is masked
      out there, its own footprint kept, unless its cells are narrower than
      MIN_MASKED_CELL_PX (the masks would take a cell from its edges). Its edge profiles
      need no such test: they end inside its own quiet zone, which a marker behind it
      cannot enter, and whatever lies beyond the quiet zone is no nearer to them than the
      black background of a marker alone."""
    fp = pred.footprints
    q = cells + 2 * QUIET_CELLS
    over = overlaps(fp)
    hulls = [fp.object_hull(j) for j in range(len(fp.object_px))]
    centres = np.array([h.mean(axis=0) if len(h) else (np.nan, np.nan) for h in hulls]).reshape(-1, 2)
    finite = np.flatnonzero(np.isfinite(centres[:, 0]))
    radius = np.array([np.linalg.norm(hulls[j] - centres[j], axis=1).max() if len(hulls[j]) else 0.0
                       for j in range(len(hulls))])
    tree = cKDTree(centres[finite]) if len(finite) else None
    reach = float(radius.max(initial=0.0) + FOOTPRINT_BLUR_PX + np.max(fp.object_err_px[finite], initial=0.0))
    plans, grown_zone = {}, {}
    for k, i in enumerate(ids_expected):
        F = fp.target_hull(k)
        if len(F) == 0:
            plans[int(i)] = Plan(NOT_IMAGED)
            continue
        edge = frame_reason(F, shape, "quiet zone")
        if edge:
            plans[int(i)] = Plan(edge)
            continue
        c = F.mean(axis=0)
        err_k = float(fp.target_err_px[k])
        cell_px = 2.0 * float(pred.minor_px[k]) / cells
        square = _scaled(F, c, cells / q)
        why = None
        for o in sorted(over[k], key=lambda o: -o.covered):
            name = fp.object_names[o.obj]
            if o.covered > 0 and o.order == "front":
                why = hidden_reason(fp, o, core=square)
            elif o.covered > 0 and o.order == "same":
                why = f"its image overlaps {name}'s at the same depth"
            elif o.order == "front" and err_k + float(fp.object_err_px[o.obj]) > QUIET_CELLS * cell_px:
                why = (f"{name}, nearer, is within the predictions' bounds "
                       f"({err_k + float(fp.object_err_px[o.obj]):.1f} px) of its image, more than its quiet "
                       "zone: it may be partly hidden")
            if why:
                break
        if why:
            plans[int(i)] = Plan(why)
            continue
        window = _scaled(F, c, (cells + WINDOW_EXTRA_CELLS) / q)
        zones, masked = [], set()
        near = tree.query_ball_point(c, float(np.linalg.norm(window - c, axis=1).max() + reach + err_k)) if tree else []
        for n in sorted(near):
            j = int(finite[n])
            m = FOOTPRINT_BLUR_PX + float(fp.object_err_px[j])
            # the window is placed from this marker's own prediction: its bound counts too
            if j != k and convex_overlap(window, hulls[j], m + err_k):
                if j not in grown_zone:
                    grown_zone[j] = grow(hulls[j], m)
                zones.append(grown_zone[j])
                masked.add(j)
        if zones and cell_px < MIN_MASKED_CELL_PX:
            plans[int(i)] = Plan(f"too small to be measured with its neighbours masked out (cells of {cell_px:.1f} px "
                                 f"at its narrowest, under {MIN_MASKED_CELL_PX:g})")
            continue
        keep = shrink(F, FOOTPRINT_BLUR_PX + err_k) if zones else None
        plans[int(i)] = Plan(None, tuple(zones), keep, frozenset(masked))
    return plans


def within_quiet_zone(mask, corners, cells):
    """``mask`` (None, or a function of the crop box giving its mask) limited to the
    marker's quiet zone, less MASK_MARGIN_PX on each side, about its black square's
    ``corners``: where what lies beyond the quiet zone is unknown (a printed marker's
    background), the template's outer ring of black would be aligned to it, and a textured
    background biased the centre by several hundredths of a pixel (tests/blender/test_printed.py)."""
    cell_px = float(np.mean(np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1))) / cells
    zone = grown(corners, cells, max(0.0, 2 * QUIET_CELLS - 2 * MASK_MARGIN_PX / cell_px))

    def limited(box):
        x0, y0, x1, y1 = box
        inside = 255 - polygon_mask((y1 - y0, x1 - x0), [zone], (x0, y0))
        return inside if mask is None else np.minimum(inside, mask(box))
    return limited


def polygon_mask(shape, zones, offset=(0, 0), keep=None):
    """A mask (uint8, 255 valid) of ``shape`` with the polygons ``zones`` (image px) off and
    then ``keep`` on again; its pixel (0, 0) is the image's pixel ``offset`` (x, y). The
    polygons are drawn to 1/16 px."""
    mask = np.full(shape, 255, np.uint8)
    o = np.asarray(offset, float)

    def fill(P, value):
        pts = np.round((np.asarray(P, float) - o) * 16).astype(np.int32)
        cv2.fillConvexPoly(mask, pts, value, cv2.LINE_8, 4)
    for Z in zones:
        fill(Z, 0)
    if keep is not None and len(keep):
        fill(keep, 255)
    return mask


def detect_aruco(img, dictionary, ids_expected, model: Model | None = None, black_surround=True):
    """ArUco markers of ``dictionary`` with the expected ids: the target point is the
    image of each marker's centre (module docstring). Returns Detections; every expected
    marker that is not used is excluded, missing or duplicated with its reason.

    With a camera ``model`` (``correspondence.Model``, predicting ``ids_expected`` in
    order), markers the first pass missed are looked for in upscaled crops around their
    predicted positions, and a marker whose centre the model's robust refit rejects (a
    misread id, at the wrong place) is excluded with its distance. Where its predictions
    carry footprints (``occlusion``), which marker hides which is decided from them for
    every expected marker, found or not, and the alignment windows are masked by them;
    the decisions are made again with the camera refitted to the aligned centres. Without
    a model, the second pass searches tiles over the whole frame and the neighbours are
    judged from the detected corners alone.

    ``black_surround``: what lies beyond each quiet zone is black (emissive markers on the
    black world), so the alignment matches the template's ring of black there too; False
    (printed markers on a background of their own): it is unknown, and the alignment
    window is the marker and its quiet zone alone (``within_quiet_zone``)."""
    if not hasattr(cv2.aruco, dictionary):
        raise InputError(f"unknown ArUco dictionary {dictionary!r}")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    params.minMarkerDistanceRate = MIN_MARKER_DISTANCE_RATE   # nested candidates are merged below
    params.minMarkerPerimeterRate = MIN_MARKER_PERIMETER_RATE
    params.perspectiveRemovePixelPerCell = PERSPECTIVE_PX_PER_CELL
    detector = cv2.aruco.ArucoDetector(d, params)
    img8 = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    corners, found, rejected = detector.detectMarkers(img8)
    found = [] if found is None else [int(i) for i in found.ravel()]
    expected = set(int(i) for i in ids_expected)
    index = {int(i): k for k, i in enumerate(ids_expected)}
    corners = list(corners)
    pred, misread = None, []
    if model is not None:
        pred = _first_prediction(model, corners, found, index)
        corners, found, misread = _near_prediction(corners, found, pred, index)
    missing = expected - set(found)
    extra = []
    if missing:
        crops = (_tile_crops(rejected, corners, img8.shape, params) if pred is None else
                 _predicted_crops(pred, index, missing, img8.shape))
        extra = _second_pass(img8, d, params, crops, missing)
    for c, i in extra:
        corners.append(c)
        found.append(i)
    groups = {}
    for c, i in zip(corners, found):
        groups.setdefault(i, []).append(c.reshape(4, 2).astype(np.float64))
    det = Detections.empty()
    if misread:
        det.notes.append(f"ids read where the camera does not put them, ignored there: {misread}")
    strays = sorted(i for i in groups if i not in expected)
    if strays:
        det.notes.append(f"ids not in the scene ignored: {strays}")
    chosen, dups = {}, []
    for i, cands in groups.items():
        if i not in expected:
            continue
        size = max(np.linalg.norm(c[0] - c[2]) for c in cands)
        centres = np.array([c.mean(axis=0) for c in cands])
        if np.linalg.norm(centres - centres[0], axis=1).max() > NESTED_CANDIDATE_DIST * size:
            dups.append(i)           # the same id at two places: two markers, not guessed
            det.reasons[i] = f"its id is read at {len(cands)} places: two markers, not guessed which"
            continue
        # candidates at one place are nested contours of one marker: the outer one is the
        # black square's edge
        chosen[i] = max(cands, key=lambda c: cv2.contourArea(c.astype(np.float32)))
    det.duplicated = sorted(dups)
    cells = d.markerSize + 2
    measure = _Measure(img, d, cells, chosen, black_surround)
    plans = occlusion_plans(pred, ids_expected, cells, img.shape) if _footprints_usable(pred) else None
    uv, why = measure.run(plans)
    final = _refit(model, ids_expected, uv)
    # decided again from the camera refitted to the aligned centres, or decided first where the
    # first pass's camera was too rough to reason with
    if final is not None and _footprints_usable(final):
        again = occlusion_plans(final, ids_expected, cells, img.shape)
        changed = sorted(i for i in chosen if plans is None or not again[i].same(plans[i]))
        if changed:
            det.notes.append(f"markers {changed}: occlusion decided {'again ' if plans else ''}with the camera "
                             "refitted to the aligned centres")
            uv, why = measure.run(again)
            final = _refit(model, ids_expected, uv)
        plans = again
    excluded = {} if plans is None else {i: p.why for i, p in plans.items() if p.why is not None}
    excluded.update(why)
    det.excluded = {int(i): excluded[int(i)] for i in ids_expected if int(i) in excluded
                    and int(i) not in det.duplicated}
    if model is not None and len(uv) >= model.min_matches:
        if final is None:
            det.notes.append("the markers found could not be fitted by a camera: their ids are unchecked")
        else:
            pred = final
            for i in final.outliers:
                off = float(np.linalg.norm(final.uv[index[int(i)]] - uv.pop(int(i))))
                det.excluded[int(i)] = (f"read {off:.1f} px from where the camera fitted to the other "
                                        "markers puts it (a misread id?)")
    det.notes += measure.notes()
    if pred is not None:
        for i in ids_expected:
            i = int(i)
            if i in uv or i in det.excluded or i in det.duplicated:
                continue
            why = _why_not_seen(pred, index[i], img.shape, cells) or (
                _low_contrast(img, pred, index[i]) if _footprints_usable(pred) else None)
            if why:
                det.excluded[i] = why
            else:
                det.reasons[i] = _why_missing(pred, index[i], rejected)
    order = [i for i in ids_expected if int(i) in uv]
    det.ids = order
    det.uv = np.array([uv[int(i)] for i in order], dtype=float).reshape(-1, 2)
    det.missing = [i for i in ids_expected if int(i) not in uv and int(i) not in det.duplicated
                   and int(i) not in det.excluded]
    det.blobs = np.array([q.mean(axis=0) for q in chosen.values()]).reshape(-1, 2)
    return det


def _refit(model, ids_expected, uv):
    """The model refitted to the aligned centres ``uv`` (id: px), or None."""
    if model is None or len(uv) < model.min_matches:
        return None
    ids = [i for i in ids_expected if int(i) in uv]
    return model.predict(ids, np.array([uv[int(i)] for i in ids]))


class _Measure:
    """The found markers' centres: edge-fitted corners, the straightness test and the
    masked pattern alignment, each alignment done once per marker and plan."""

    def __init__(self, img, d, cells, chosen, black_surround=True):
        self.img, self.d, self.cells, self.chosen = img, d, cells, chosen
        self.black_surround = black_surround
        self.edges = {i: refine_marker_corners(img, raw, cells) for i, raw in chosen.items()}
        self.quads = {i: raw if self.edges[i] is None else self.edges[i] for i, raw in chosen.items()}
        self.cache, self.straightness = {}, {}
        self.masked, self.fallback = set(), set()

    def run(self, plans):
        """({id: centre px}, {id: why it is not used}) for the found markers; ``plans``
        from ``occlusion_plans``, or None: the neighbours judged from the detected corners
        (``neighbours``)."""
        why, zones = {}, {}
        self.masked, self.fallback = set(), set()
        if plans is None:
            around = neighbours(self.chosen, self.cells, self.img.shape)   # OpenCV's corners
            for i, (w, _) in around.items():
                if w is not None:
                    why[i] = w
            # the neighbours masked out are placed from their edge-fitted corners: OpenCV's
            # (off by tenths of a pixel, more on small markers) leave a neighbour's blurred
            # quiet zone in the window (0.05-0.15 px of bias at 1.6 sides apart, synthetic;
            # 0.005 px with exact masks)
            quads = {i: self.chosen[i] if i in why else q for i, q in self.quads.items()}
            for i, (w, mask) in neighbours(quads, self.cells, self.img.shape).items():
                if w is not None:
                    why.setdefault(i, w)
                zones[i] = (tuple(mask), None, ("corners", tuple(sorted(j for j in quads if j != i))))
        else:
            for i in self.chosen:
                p = plans[i]
                if p.why is not None:
                    why[i] = p.why
                else:
                    zones[i] = (p.zones, p.keep, ("plan", p.key()))
        why.update(self._bent(why))
        uv = {}
        for i in self.chosen:
            if i in why:
                continue
            z, keep, key = zones.get(i, ((), None, None))
            ck = (i, key)
            if ck not in self.cache:
                self.cache[ck] = self._align(i, z, keep, grown_already=plans is not None)
            centre, how = self.cache[ck]
            if centre is None:
                why[i] = how
                continue
            uv[i] = centre
            if how == "diagonals":
                self.fallback.add(i)
            if z:
                self.masked.add(i)
        return uv, why

    def _bent(self, why):
        """Straightness is noise-limited on a render (a few hundredths of a pixel at 16
        samples), so an edge is bent when it is well beyond the frame's typical marker."""
        for i in self.chosen:
            if i not in why and i not in self.straightness:
                self.straightness[i] = (None if self.edges[i] is None else
                                        edge_straightness(self.img, self.quads[i], self.cells))
        bent = {i: self.straightness[i] for i in self.chosen if i not in why and self.straightness[i] is not None}
        median = float(np.median(list(bent.values()))) if bent else 0.0
        limit = max(EDGE_BENT_FACTOR * median, EDGE_MAX_RMS_PX)
        return {i: (f"its edges are not straight ({b:.3f} px RMS from their lines, the frame's markers "
                    f"{median:.3f}): a neighbour or something in front reaches them")
                for i, b in bent.items() if b > limit}

    def _align_printed(self, i, start, mask):
        """A printed marker's alignment within its quiet zone (``within_quiet_zone``), about
        ``start``, or again about the square it aligned to where ``start`` is OpenCV's
        rough corners (its edges not fitted); then (centre, "ecc"), or (None, why) where a
        shadow falls across it (``_shadowed``, on the aligned square); None where it did not
        converge, or (None, why) where it did not and ``start`` lies in a shadow."""
        got = marker_alignment_ecc(self.img, self.d, i, start, self.cells, within_quiet_zone(mask, start, self.cells))
        if got is not None and self.edges[i] is None:
            got = marker_alignment_ecc(self.img, self.d, i, got[1], self.cells,
                                       within_quiet_zone(mask, got[1], self.cells))
        shadow = self._shadowed(start if got is None else got[1], mask)
        if shadow:
            return None, shadow
        return None if got is None else (got[0], "ecc")

    def _shadowed(self, q, mask):
        """Why the printed marker of black square ``q`` lies partly in a shadow, or None:
        its quiet zone's middle (SHADOW_EDGE_MARGIN_PX clear of its edges' blur), where ``mask``
        (the alignment's, neighbours masked out) leaves it, is not uniformly lit (SHADOW_RATIO)."""
        cell_px = float(np.mean(np.linalg.norm(q - np.roll(q, 1, axis=0), axis=1))) / self.cells
        m = 2 * SHADOW_EDGE_MARGIN_PX / cell_px
        if m >= QUIET_CELLS:
            return None                          # a quiet zone too narrow to tell
        outer, inner = grown(q, self.cells, 2 * QUIET_CELLS - m), grown(q, self.cells, m)
        H, W = self.img.shape
        x0, y0 = np.maximum(np.floor(outer.min(axis=0)).astype(int), 0)
        x1, y1 = np.minimum(np.ceil(outer.max(axis=0)).astype(int) + 1, [W, H])
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        ring = polygon_mask((y1 - y0, x1 - x0), [outer], (x0, y0), inner) == 0
        if mask is not None:
            ring &= mask((x0, y0, x1, y1)) > 0
        vals = self.img[y0:y1, x0:x1][ring]
        if vals.size < 4:
            return None
        lo, hi = np.percentile(vals, [5, 95])
        if lo < SHADOW_RATIO * hi:
            return (f"a shadow falls across it: its quiet zone's darker pixels are {lo / hi:.2f} of its brighter "
                    f"ones (5th and 95th percentile), under {SHADOW_RATIO:g}")
        return None

    def _align(self, i, zones, keep, grown_already):
        start = self.quads[i]
        mask = None
        if zones:
            def mask(box):
                x0, y0, x1, y1 = box
                if grown_already:
                    return polygon_mask((y1 - y0, x1 - x0), zones, (x0, y0), keep)
                return neighbour_mask((y1 - y0, x1 - x0), zones, (x0, y0))
        if not self.black_surround:
            got = self._align_printed(i, start, mask)
            if got is not None:
                return got
        else:
            centre = marker_centre_ecc(self.img, self.d, i, start, self.cells, mask)
            if centre is not None:
                return centre, "ecc"
        if self.edges[i] is None:
            # OpenCV's corners alone (a nested contour, at times) are off by tenths of a pixel
            return None, "its edges could not be fitted and its pattern alignment did not converge"
        centre = centre_from_diagonals(start)
        if centre is None:
            return None, "its pattern alignment did not converge and its corners' diagonals do not meet"
        return centre, "diagonals"

    def notes(self):
        out = []
        if self.masked:
            out.append(f"markers {sorted(self.masked)}: neighbours masked out of the pattern alignment")
        if self.fallback:
            out.append(f"markers {sorted(self.fallback)}: pattern alignment did not converge, "
                       "centre from the edge-fitted corners' diagonals")
        return out


def _low_contrast(img, pred, k):
    """Why a marker not found cannot be read for its contrast: its predicted image spans
    less than MIN_CONTRAST of the full scale (5th to 95th percentile), or None."""
    fp = pred.footprints
    if fp is None:
        return None
    F = fp.target_hull(k)
    if len(F) == 0:
        return None
    H, W = img.shape
    x0, y0 = np.maximum(np.floor(F.min(axis=0)).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(F.max(axis=0)).astype(int) + 1, [W, H])
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    inside = polygon_mask((y1 - y0, x1 - x0), [F], (x0, y0)) == 0
    vals = img[y0:y1, x0:x1][inside]
    if vals.size < 4:
        return None
    lo, hi = np.percentile(vals, [5, 95])
    if hi - lo < MIN_CONTRAST:
        return (f"below the frame's contrast: its image spans {hi - lo:.2f} of the full scale (5th to 95th "
                f"percentile), under {MIN_CONTRAST:g}")
    return None


def _why_missing(pred, k, rejected):
    """Why a marker that should have been seen is missing: what the detector had near its
    prediction."""
    reach = float(pred.err_px[k] + pred.radius_px[k])
    near = [c for c in (rejected or ()) if np.linalg.norm(c.reshape(4, 2).mean(axis=0) - pred.uv[k]) <= reach]
    if near:
        return (f"a square candidate near its prediction was not decoded as this id, in the frame nor in an "
                f"upscaled crop around it ({len(near)} candidate(s) within {reach:.1f} px)")
    return f"no square candidate within {reach:.1f} px of its prediction, in the frame nor in an upscaled crop"
