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
     and the report's notes say so.
The accuracy of the whole is measured by ``benchmarks/accuracy.py`` (closerange-aruco).
An id seen at two places is *duplicated* and dropped.
"""

import cv2
import numpy as np

from ..errors import InputError
from .detections import Detections
from .edges import fit_line, intersect_lines, sample_profiles, step_edges

MIN_EDGE_PX = 8            # a marker edge shorter than this gives too few profiles to fit
EDGE_SPAN = (0.1, 0.9)     # profiles along the middle 80 % of an edge: the corners are blurred
PROFILES_PER_PX = 0.8      # one profile per pixel of that middle part
MIN_PROFILES = 8
EDGE_REACH_CELLS = 0.6     # profile half-length: inside the border cell and the quiet zone
PROFILE_STEP_PX = 0.05     # sampling step along a profile
TEMPLATE_CELL_PX = 8       # ECC template pixels per marker cell
ECC_ITERATIONS = 30        # started from the edge-fitted corners ECC converges in a few steps
ECC_EPS = 1e-6
ECC_MAX_SHIFT = 0.1        # of the marker's diagonal: a centre further from the corners' is refused
NESTED_CANDIDATE_DIST = 0.25  # of the marker's diagonal: candidates of one id closer than this are one marker
MIN_MARKER_DISTANCE_RATE = 0.01  # OpenCV 4.11 default 0.125 drops small markers next to a nested candidate


def refine_marker_corners(img, corners, cells):
    """Corners (4, 2) of a marker's black square from straight-line fits of its 4 edges:
    one profile per pixel of edge length over its middle 80 %."""
    centre = corners.mean(axis=0)
    lines = []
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
        lines.append(fit_line(base[good] + (x[good] - reach)[:, None] * n[None]))
    out = []
    for k in range(4):
        corner = intersect_lines(*lines[k - 1], *lines[k])
        if corner is None:
            return None
        out.append(corner)
    return np.array(out)


def marker_centre_ecc(img, dictionary, marker_id, corners, cells):
    """The marker's centre from aligning its whole ideal pattern (every cell edge, not
    only the outer four) to the image: cv2.findTransformECC with a homography, started
    from ``corners`` (4, 2). Returns (2,) px or None if it does not converge nearby."""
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
    try:
        _, H = cv2.findTransformECC(T, img, H0, cv2.MOTION_HOMOGRAPHY,
                                    (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, ECC_ITERATIONS, ECC_EPS),
                                    None, 1)
    except cv2.error:
        return None
    c = H.astype(np.float64) @ np.array([(n - 1) / 2, (n - 1) / 2, 1.0])
    centre = c[:2] / c[2]
    if not np.all(np.isfinite(centre)) or np.linalg.norm(centre - corners.mean(axis=0)) > ECC_MAX_SHIFT * \
            np.linalg.norm(corners[0] - corners[2]):
        return None
    return centre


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


def detect_aruco(img, dictionary, ids_expected):
    """ArUco markers of ``dictionary`` with the expected ids: the target point is the
    image of each marker's centre (module docstring). Returns Detections."""
    if not hasattr(cv2.aruco, dictionary):
        raise InputError(f"unknown ArUco dictionary {dictionary!r}")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    params.minMarkerDistanceRate = MIN_MARKER_DISTANCE_RATE   # nested candidates are merged below
    detector = cv2.aruco.ArucoDetector(d, params)
    img8 = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    corners, found, _ = detector.detectMarkers(img8)
    found = [] if found is None else [int(i) for i in found.ravel()]
    expected = set(int(i) for i in ids_expected)
    groups = {}
    for c, i in zip(corners, found):
        groups.setdefault(i, []).append(c.reshape(4, 2).astype(np.float64))
    det = Detections.empty()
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
            centre = centre_from_diagonals(start)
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
