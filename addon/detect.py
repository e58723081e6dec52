"""Target detection with OpenCV (pure: no bpy). Pixels: u right, v down, first pixel's
centre at 0 (OpenCV's convention, ``dltlab.core.frames``).

Discs (``detect_discs``): threshold, connected components, then the intensity-weighted
centroid of each component's pixels (grown by a 2-pixel ring so the anti-aliased rim is
counted). The background is black (0), so no background term is needed. The centroid of
a disc's image is not exactly the image of its centre under perspective (eccentricity,
~ (radius/distance)^2 x tilt); it is negligible for small, camera-facing discs.
Components touching the frame edge are rejected.

Correspondence for discs (``match_by_prediction``): predicted positions from an
approximate camera; each prediction takes the nearest blob inside a gate of 0.4 x the
smallest predicted spacing. A prediction with no blob is *missing*, one with two blobs
in its gate is *ambiguous*, a blob claimed by two predictions is *duplicated*; none of
these is guessed. A second pass re-predicts from the DLT of the first matches.

ArUco (``detect_aruco``): cv2.aruco.ArucoDetector finds markers and ids. Its corners are
biased (FIELD_NOTES: 0.4 px; diagonals of cornerSubPix corners measured 0.15 px RMS on
the close-range field), so:
  1. each of the black square's four outer edges is refitted as a straight line through
     sub-pixel step positions along its normal (``_step_edges``: the area under the step,
     which a symmetric pixel filter leaves on the edge); the lines meet at the corners
     (0.031 px RMS for the centre by diagonals, 16 samples);
  2. from those corners, the whole ideal marker pattern (every cell edge, the quiet zone
     and one cell of the black background around it) is aligned to the image with
     cv2.findTransformECC (homography); the target point is the image of the pattern's
     centre (0.014 px RMS at 16 samples, 0.0054 px at 64). Where ECC does not converge
     the diagonals of step 1 are used, and the report says so.
An id seen twice is *duplicated* and dropped.
"""

from dataclasses import dataclass, field

import cv2
import numpy as np

from .core.errors import InputError


@dataclass
class Detections:
    ids: list                     # matched target ids
    uv: np.ndarray                # (N, 2) px
    missing: list = field(default_factory=list)
    duplicated: list = field(default_factory=list)
    ambiguous: list = field(default_factory=list)
    unmatched_blobs: int = 0
    notes: list = field(default_factory=list)


def read_image(path):
    """A rendered PNG as float32 in 0..1 (grey)."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"cannot read image {path}")
    if img.ndim == 3:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY)
    scale = 65535.0 if img.dtype == np.uint16 else 255.0 if img.dtype == np.uint8 else 1.0
    return img.astype(np.float32) / scale


def find_blobs(img, threshold=0.25, min_area=4):
    """Intensity-weighted centroids (M, 2) of bright components, and their areas (M,)."""
    mask = (img > threshold).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    H, W = img.shape
    ring = np.ones((5, 5), np.uint8)  # grow each component by 2 px to take in its rim
    out, areas = [], []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if area < min_area:
            continue
        if x <= 1 or y <= 1 or x + w >= W - 1 or y + h >= H - 1:
            continue
        x0, y0, x1, y1 = max(0, x - 3), max(0, y - 3), min(W, x + w + 3), min(H, y + h + 3)
        win = img[y0:y1, x0:x1]
        lab = labels[y0:y1, x0:x1]
        grown = cv2.dilate((lab == k).astype(np.uint8), ring).astype(bool)
        sel = (lab == k) | (grown & (lab == 0))
        wgt = np.where(sel, win, 0.0).astype(np.float64)
        s = wgt.sum()
        yy, xx = np.mgrid[y0:y1, x0:x1]
        out.append(((wgt * xx).sum() / s, (wgt * yy).sum() / s))
        areas.append(area)
    return np.array(out, dtype=float).reshape(-1, 2), np.array(areas)


def match_by_prediction(blobs, ids, predicted, gate=None):
    """Assign blobs (M, 2) to targets with predicted pixels (N, 2). Returns Detections."""
    predicted = np.asarray(predicted, float)
    if gate is None:
        d = np.linalg.norm(predicted[:, None] - predicted[None], axis=-1)
        d[np.diag_indices_from(d)] = np.inf
        gate = 0.4 * float(d.min()) if len(predicted) > 1 else 20.0
    det = Detections([], np.zeros((0, 2)))
    if len(blobs) == 0:
        det.missing = list(ids)
        return det
    dist = np.linalg.norm(predicted[:, None] - blobs[None], axis=-1)  # (N, M)
    claims = {}
    chosen = {}
    for i, pid in enumerate(ids):
        inside = np.flatnonzero(dist[i] <= gate)
        if len(inside) == 0:
            det.missing.append(pid)
        elif len(inside) > 1:
            det.ambiguous.append(pid)
        else:
            chosen[pid] = int(inside[0])
            claims.setdefault(int(inside[0]), []).append(pid)
    for b, pids in claims.items():
        if len(pids) > 1:
            det.duplicated.extend(pids)
            for p in pids:
                chosen.pop(p)
    order = [p for p in ids if p in chosen]
    det.ids = order
    det.uv = blobs[[chosen[p] for p in order]].reshape(-1, 2)
    det.unmatched_blobs = len(blobs) - len(set(chosen.values()))
    return det


def detect_discs(img, ids, predicted_uv, threshold=0.25, refine=None):
    """Discs: blobs matched to predicted pixels. ``refine(det) -> predicted (N, 2)`` may
    re-predict from the first matches (second pass with a tighter gate)."""
    blobs, _ = find_blobs(img, threshold)
    det = match_by_prediction(blobs, ids, predicted_uv)
    if refine is not None and len(det.ids) >= 6:
        better = refine(det)
        if better is not None:
            d = np.linalg.norm(better[:, None] - better[None], axis=-1)
            d[np.diag_indices_from(d)] = np.inf
            det2 = match_by_prediction(blobs, ids, better, gate=min(0.4 * float(d.min()), 10.0))
            det2.notes.append("second pass: re-predicted from the first matches' DLT")
            det = det2
    det.notes.append(f"{len(blobs)} bright components")
    return det


def _intersect_diagonals(c):
    """Intersection of the lines c0-c2 and c1-c3 of a quadrilateral (4, 2)."""
    p, r = c[0], c[2] - c[0]
    q, s = c[1], c[3] - c[1]
    den = r[0] * s[1] - r[1] * s[0]
    if abs(den) < 1e-12:
        return None
    t = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / den
    return p + t * r


def _step_edges(profiles, step):
    """Positions of dark-to-bright steps in profiles (P, S) sampled every ``step`` px.

    For a step from lo to hi blurred by any kernel, the area above lo between the window's
    ends is (hi - lo) (end - edge): the edge follows from the integral, with no dependence
    on where the samples fall (a half-level crossing of interpolated samples has that).
    Returns (P,) positions from the window's start, NaN where there is no clear step."""
    k = max(3, profiles.shape[1] // 8)
    lo, hi = profiles[:, :k].mean(axis=1), profiles[:, -k:].mean(axis=1)
    contrast = hi - lo
    ok = contrast > 0.3
    norm = np.clip((profiles - lo[:, None]) / np.where(ok, contrast, 1.0)[:, None], 0.0, 1.0)
    area = (norm[:, 1:] + norm[:, :-1]).sum(axis=1) * 0.5 * step   # trapezoid rule
    return np.where(ok, (profiles.shape[1] - 1) * step - area, np.nan)


def refine_marker_corners(img, corners, cells):
    """Corners (4, 2) of a marker's black square from straight-line fits of its 4 edges:
    one profile per pixel of edge length over its middle 80 %."""
    centre = corners.mean(axis=0)
    lines = []
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        t = b - a
        length = float(np.linalg.norm(t))
        if length < 8:
            return None
        t /= length
        n = np.array([t[1], -t[0]])
        if n @ (0.5 * (a + b) - centre) < 0:
            n = -n                                   # outwards: black border -> white quiet zone
        reach = 0.6 * length / cells                 # stays inside the border cell and the quiet zone
        step = 0.05
        offs = np.arange(-reach, reach + 1e-9, step)
        along = np.linspace(0.1, 0.9, max(8, int(0.8 * length)))
        base = a[None] + along[:, None] * (b - a)[None]                 # (P, 2)
        q = base[:, None, :] + offs[None, :, None] * n[None, None, :]    # (P, S, 2)
        prof = cv2.remap(img, q[..., 0].astype(np.float32), q[..., 1].astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        x = _step_edges(prof.astype(np.float64), step)
        good = np.isfinite(x)
        if good.sum() < len(x) // 2:
            return None
        pts = base[good] + (x[good] - reach)[:, None] * n[None]
        m = pts.mean(axis=0)
        direction = np.linalg.svd(pts - m)[2][0]
        lines.append((m, direction))
    out = []
    for k in range(4):
        (p1, d1), (p2, d2) = lines[k - 1], lines[k]
        A = np.column_stack([d1, -d2])
        if abs(np.linalg.det(A)) < 1e-9:
            return None
        s1, _ = np.linalg.solve(A, p2 - p1)
        out.append(p1 + s1 * d1)
    return np.array(out)


TEMPLATE_CELL_PX = 8


def marker_centre_ecc(img, dictionary, marker_id, corners, cells):
    """The marker's centre from aligning its whole ideal pattern (every cell edge, not
    only the outer four) to the image: cv2.findTransformECC with a homography, started
    from ``corners`` (4, 2). Returns (2,) px or None if it does not converge nearby."""
    k = TEMPLATE_CELL_PX
    pattern = cv2.aruco.generateImageMarker(dictionary, int(marker_id), cells * k, borderBits=1)
    T = np.pad(pattern, k, constant_values=255).astype(np.float32) / 255.0
    # One cell of the black background around the white quiet zone: without it the
    # template's outer ring (white) meets the image's blurred quiet-zone edge, which
    # biased the centre (0.0128 -> 0.0054 px RMS at 64 samples on the close-range field).
    T = np.pad(T, k, constant_values=0.0)
    n = T.shape[0]
    b = 2 * k  # the black square's corners, in template pixels (centres at integers: - 0.5)
    src = np.array([[b, b], [n - b, b], [n - b, n - b], [b, n - b]], np.float32) - 0.5
    H0 = cv2.getPerspectiveTransform(src, corners.astype(np.float32)).astype(np.float32)
    try:
        # started from the edge-fitted corners it converges in a few steps: 30 iterations
        # gave the same centres as 200 (0.0137 / 0.0054 px at 16 / 64 samples) in a third of the time
        _, H = cv2.findTransformECC(T, img, H0, cv2.MOTION_HOMOGRAPHY,
                                    (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 1e-6), None, 1)
    except cv2.error:
        return None
    c = H.astype(np.float64) @ np.array([(n - 1) / 2, (n - 1) / 2, 1.0])
    centre = c[:2] / c[2]
    if not np.all(np.isfinite(centre)) or np.linalg.norm(centre - corners.mean(axis=0)) > 0.1 * np.linalg.norm(
            corners[0] - corners[2]):
        return None
    return centre


def detect_aruco(img, dictionary, ids_expected):
    """ArUco markers: target point = intersection of the refined corners' diagonals."""
    if not hasattr(cv2.aruco, dictionary):
        raise InputError(f"unknown ArUco dictionary {dictionary!r}")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    # the default (0.05) drops some small markers next to a nested candidate; nested
    # candidates of one marker are merged below instead
    params.minMarkerDistanceRate = 0.01
    detector = cv2.aruco.ArucoDetector(d, params)
    img8 = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    corners, found, _ = detector.detectMarkers(img8)
    found = [] if found is None else [int(i) for i in found.ravel()]
    expected = set(int(i) for i in ids_expected)
    groups = {}
    for c, i in zip(corners, found):
        groups.setdefault(i, []).append(c.reshape(4, 2).astype(np.float64))
    det = Detections([], np.zeros((0, 2)))
    strays = sorted(i for i in groups if i not in expected)
    if strays:
        det.notes.append(f"ids not in the scene ignored: {strays}")
    chosen, dups = {}, []
    for i, cands in groups.items():
        if i not in expected:
            continue
        size = max(np.linalg.norm(c[0] - c[2]) for c in cands)
        centres = np.array([c.mean(axis=0) for c in cands])
        if np.linalg.norm(centres - centres[0], axis=1).max() > 0.25 * size:
            dups.append(i)           # the same id at two places: two markers, not guessed
            continue
        # candidates at one place are nested contours of one marker: the outer one is the
        # black square's edge
        chosen[i] = max(cands, key=lambda c: cv2.contourArea(c.astype(np.float32)))
    det.duplicated = sorted(dups)
    uv = {}
    cells = d.markerSize + 2
    fallback = []
    for i, raw in chosen.items():
        edges = refine_marker_corners(img, raw, cells)
        start = raw if edges is None else edges
        centre = marker_centre_ecc(img, d, i, start, cells)
        if centre is None:
            centre = _intersect_diagonals(start)
            fallback.append(i)
        if centre is not None:
            uv[i] = centre
    if fallback:
        det.notes.append(f"markers {fallback}: pattern alignment did not converge, "
                         "centre from the edge-fitted corners' diagonals")
    order = [i for i in ids_expected if int(i) in uv]
    det.ids = order
    det.uv = np.array([uv[int(i)] for i in order], dtype=float).reshape(-1, 2)
    det.missing = [i for i in ids_expected if int(i) not in uv and int(i) not in det.duplicated]
    return det
