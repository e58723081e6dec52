"""Synthetic images with known sub-pixel truth for the ``dltlab.detect`` tests.

Pixels: u right, v down, the first pixel's centre at (0, 0); pixel (i, j) covers
[j - 0.5, j + 0.5] x [i - 0.5, i + 0.5]. Every image is float32, black (0) background,
white (1) targets, anti-aliased by the exact area of each pixel that a shape covers (a
box pixel filter), optionally followed by a small symmetric Gaussian (``blur``).

* discs: the area of a pixel inside a circle, by a fine 1-D integral across the pixel of
  the chord's overlap with it (error ~1e-6 of a pixel's area);
* polygons (squares, the cells of a warped ArUco marker): the exact area, by clipping
  the pixel square against the polygon (Sutherland-Hodgman) and the shoelace formula.
  A homography maps each marker cell to a quadrilateral, so a warped marker is rendered
  exactly too (a regular grid of sub-samples would quantize a near axis-aligned edge to
  1/n px, which is no truth at the 0.01 px level).
"""

import cv2
import numpy as np

DICTIONARY = "DICT_4X4_250"
QUIET_CELLS = 1          # as addon/blender/targets.py: one white cell around the black square


# --------------------------------------------------------------------------- discs

def add_disc(img, cx, cy, r, value=1.0, n_sub=512):
    """Add the area coverage of the disc |(u, v) - (cx, cy)| <= r (times ``value``) to ``img``."""
    H, W = img.shape
    j0, j1 = max(0, int(np.floor(cx - r - 1))), min(W, int(np.ceil(cx + r + 2)))
    i0, i1 = max(0, int(np.floor(cy - r - 1))), min(H, int(np.ceil(cy + r + 2)))
    jj = np.arange(j0, j1)
    ii = np.arange(i0, i1)
    # midpoints of n_sub strips across each pixel column (u)
    t = (np.arange(n_sub) + 0.5) / n_sub - 0.5
    u = jj[:, None] + t[None, :]                               # (J, n)
    h = np.sqrt(np.maximum(r * r - (u - cx) ** 2, 0.0))        # half chord
    lo, hi = cy - h, cy + h                                    # (J, n)
    y0 = (ii - 0.5)[:, None, None]
    y1 = (ii + 0.5)[:, None, None]
    overlap = np.clip(np.minimum(hi[None], y1) - np.maximum(lo[None], y0), 0.0, None)  # (I, J, n)
    img[i0:i1, j0:j1] += (value * overlap.mean(axis=2)).astype(img.dtype)
    return img


def disc_image(shape, discs, blur=0.0):
    """An image with discs [(cx, cy, r), ...]."""
    img = np.zeros(shape, np.float64)
    for cx, cy, r in discs:
        add_disc(img, cx, cy, r)
    return finish(img, blur)


# --------------------------------------------------------------------------- polygons

def _clip(poly, a, b, c):
    """Sutherland-Hodgman: the part of polygon ``poly`` with a x + b y <= c."""
    out = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k], poly[(k + 1) % n]
        fp = a * p[0] + b * p[1] - c
        fq = a * q[0] + b * q[1] - c
        if fp <= 0:
            out.append(p)
        if (fp < 0 < fq) or (fq < 0 < fp):
            s = fp / (fp - fq)
            out.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
    return out


def _area(poly):
    if len(poly) < 3:
        return 0.0
    x = np.array([p[0] for p in poly])
    y = np.array([p[1] for p in poly])
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_coverage(shape, poly):
    """(H, W) float64: the area of each pixel inside the convex polygon ``poly`` (K, 2)."""
    poly = np.asarray(poly, float)
    if _signed_area(poly) < 0:
        poly = poly[::-1]
    H, W = shape
    cov = np.zeros(shape)
    j0, j1 = max(0, int(np.floor(poly[:, 0].min())) - 1), min(W, int(np.ceil(poly[:, 0].max())) + 2)
    i0, i1 = max(0, int(np.floor(poly[:, 1].min())) - 1), min(H, int(np.ceil(poly[:, 1].max())) + 2)
    if j0 >= j1 or i0 >= i1:
        return cov
    jj, ii = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1))
    # signed distances of pixel centres to each edge, positive inside: with a positive
    # shoelace area the interior is left of each edge, along (-d_y, d_x)
    dists = []
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        d = q - p
        n = np.array([-d[1], d[0]]) / np.linalg.norm(d)   # left normal: inside for CCW
        dists.append((jj - p[0]) * n[0] + (ii - p[1]) * n[1])
    dists = np.array(dists)
    half_diag = np.sqrt(0.5) + 1e-9
    inside = dists.min(axis=0) > half_diag
    outside = dists.min(axis=0) < -half_diag
    block = np.where(inside, 1.0, 0.0)
    for i, j in zip(*np.nonzero(~inside & ~outside)):
        u, v = jj[i, j], ii[i, j]
        piece = [tuple(p) for p in poly]
        for a, b, c in ((1, 0, u + 0.5), (-1, 0, -(u - 0.5)), (0, 1, v + 0.5), (0, -1, -(v - 0.5))):
            piece = _clip(piece, a, b, c)
            if not piece:
                break
        block[i, j] = _area(piece)
    cov[i0:i1, j0:j1] = block
    return cov


def _signed_area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def finish(img, blur=0.0):
    """float32, optionally blurred by a symmetric Gaussian of ``blur`` px (the pixel filter)."""
    img = np.asarray(img, np.float64)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur, borderType=cv2.BORDER_CONSTANT)
    return img.astype(np.float32)


# --------------------------------------------------------------------------- homographies

def apply_h(H, pts):
    pts = np.atleast_2d(np.asarray(pts, float))
    q = np.column_stack([pts, np.ones(len(pts))]) @ H.T
    return q[:, :2] / q[:, 2:3]


def random_homography(rng, centre, size, cells, perspective=0.1):
    """A homography from marker-pattern coordinates (cells; the black square is
    [0, cells]^2) to image pixels: a square of about ``size`` px (the black square),
    rotated at random, centred near ``centre``, its corners moved by up to
    ``perspective`` x size (mild perspective, convex)."""
    ang = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(ang), np.sin(ang)
    R = np.array([[c, -s], [s, c]])
    sq = np.array([[0, 0], [cells, 0], [cells, cells], [0, cells]], float)
    img = (sq - cells / 2) / cells * size @ R.T + np.asarray(centre, float)
    img += rng.uniform(-perspective, perspective, (4, 2)) * size
    return cv2.getPerspectiveTransform(sq.astype(np.float32), img.astype(np.float32)).astype(np.float64)


# --------------------------------------------------------------------------- ArUco markers

def marker_bits(marker_id, dictionary=DICTIONARY):
    """The ideal pattern, one value per cell (cells, cells), 1 white / 0 black, black
    border included (cv2.aruco.generateImageMarker, borderBits=1)."""
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    cells = d.markerSize + 2
    return (cv2.aruco.generateImageMarker(d, int(marker_id), cells, borderBits=1) > 127).astype(float)


def add_marker(img, marker_id, H, dictionary=DICTIONARY):
    """Add a marker (black square of ``cells`` cells, plus the white quiet zone of
    QUIET_CELLS around it) warped by H (pattern cells -> pixels) to ``img``, which must be
    black there. Returns the marker's true centre (2,) and black-square corners (4, 2)."""
    bits = marker_bits(marker_id, dictionary)
    cells = bits.shape[0]
    q = QUIET_CELLS

    def quad(x0, y0, x1, y1):
        return apply_h(H, [[x0, y0], [x1, y0], [x1, y1], [x0, y1]])

    # white quiet zone: the outer square minus the black square (areas are additive)
    img += polygon_coverage(img.shape, quad(-q, -q, cells + q, cells + q))
    img -= polygon_coverage(img.shape, quad(0, 0, cells, cells))
    for r in range(cells):
        for c in range(cells):
            if bits[r, c]:
                img += polygon_coverage(img.shape, quad(c, r, c + 1, r + 1))
    centre = apply_h(H, [[cells / 2, cells / 2]])[0]
    return centre, quad(0, 0, cells, cells)


def marker_image(shape, markers, blur=0.0, dictionary=DICTIONARY):
    """An image with markers [(id, H), ...]. Returns (float32 image, centres (M, 2),
    black-square corners (M, 4, 2))."""
    img = np.zeros(shape)
    centres, corners = [], []
    for mid, H in markers:
        c, k = add_marker(img, mid, H, dictionary)
        centres.append(c)
        corners.append(k)
    np.clip(img, 0.0, 1.0, out=img)   # round-off of the additive quiet zone
    return finish(img, blur), np.array(centres), np.array(corners)


def oblique_homography(centre, side, angle, tilt=0.0, cells=6):
    """Pattern cells -> pixels: a square of ``side`` px rotated by ``angle``, or, tilted, a
    rectangle ``side`` px across at its narrowest (side / cos(tilt) the other way), the
    foreshortening along the marker's first axis (orthographic)."""
    s = np.array([side / cells / np.cos(tilt), side / cells])
    c, n = np.cos(angle), np.sin(angle)
    A = np.array([[c, -n], [n, c]]) @ np.diag(s)
    t = np.asarray(centre, float) - A @ np.array([cells / 2, cells / 2])
    return np.array([[A[0, 0], A[0, 1], t[0]], [A[1, 0], A[1, 1], t[1]], [0.0, 0.0, 1.0]])


class KnownCamera:
    """A ``detect.correspondence.Model`` for synthetic frames: every target predicted at a
    given position with a given error bound and image size, whatever was matched (the
    camera a check knows after its first matches, to within ``err_px``)."""

    min_matches = 4

    def __init__(self, uv, err_px, radius_px, minor_px=None):
        from dltlab.detect.correspondence import Prediction
        uv = np.asarray(uv, float).reshape(-1, 2)
        n = len(uv)
        minor = radius_px if minor_px is None else minor_px
        self.prediction = Prediction(uv, np.full(n, float(err_px)), np.broadcast_to(radius_px, (n,)).astype(float),
                                     np.broadcast_to(minor, (n,)).astype(float), source="known")

    def predict(self, ids, uv):
        return self.prediction
