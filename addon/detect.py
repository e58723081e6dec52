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

ArUco (``detect_aruco``): cv2.aruco.ArucoDetector finds markers and ids; each marker's
four outer corners are refined with cv2.cornerSubPix on the float image, and the target
point is the intersection of the diagonals (the image of the marker's centre, exact
under perspective). FIELD_NOTES measured raw corners at 0.4 px RMS bias here, the
diagonal intersection at 0.03 to 0.06 px. An id seen twice is *duplicated* and dropped.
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
    grown = cv2.dilate(labels.astype(np.float32), np.ones((5, 5), np.uint8))  # label ring of 2 px
    out, areas = [], []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if area < min_area:
            continue
        if x <= 1 or y <= 1 or x + w >= W - 1 or y + h >= H - 1:
            continue
        x0, y0, x1, y1 = max(0, x - 3), max(0, y - 3), min(W, x + w + 3), min(H, y + h + 3)
        win = img[y0:y1, x0:x1]
        sel = (labels[y0:y1, x0:x1] == k) | ((grown[y0:y1, x0:x1] == k) & (labels[y0:y1, x0:x1] == 0))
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


def detect_aruco(img, dictionary, ids_expected):
    """ArUco markers: target point = intersection of the refined corners' diagonals."""
    if not hasattr(cv2.aruco, dictionary):
        raise InputError(f"unknown ArUco dictionary {dictionary!r}")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    detector = cv2.aruco.ArucoDetector(d, params)
    img8 = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    corners, found, _ = detector.detectMarkers(img8)
    found = [] if found is None else [int(i) for i in found.ravel()]
    expected = set(int(i) for i in ids_expected)
    counts = {}
    for i in found:
        counts[i] = counts.get(i, 0) + 1
    det = Detections([], np.zeros((0, 2)))
    det.duplicated = sorted(i for i, n in counts.items() if n > 1)
    strays = sorted(i for i in counts if i not in expected)
    if strays:
        det.notes.append(f"ids not in the scene ignored: {strays}")
    uv = {}
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    for c, i in zip(corners, found):
        if counts[i] > 1 or i not in expected:
            continue
        c = c.reshape(4, 2).astype(np.float32)
        side = float(np.linalg.norm(c[0] - c[2])) / np.sqrt(2)
        win = int(max(2, min(8, side / 8)))
        c = cv2.cornerSubPix(img, c.copy(), (win, win), (-1, -1), crit)
        centre = _intersect_diagonals(c.astype(np.float64))
        if centre is not None:
            uv[i] = centre
    order = [i for i in ids_expected if int(i) in uv]
    det.ids = order
    det.uv = np.array([uv[int(i)] for i in order], dtype=float).reshape(-1, 2)
    det.missing = [i for i in ids_expected if int(i) not in uv and int(i) not in det.duplicated]
    return det
