"""ChArUco boards: corner ids from OpenCV, each corner refined by pattern alignment (pure).

``cv2.aruco.CharucoDetector`` finds a board's markers and interpolates its inner
chessboard corners, with ids; those corners are OpenCV's. Each corner is then refined
the way the markers are: a patch of the ideal board around it (CORNER_PATCH_SQUARES on
each side, markers' parts included, so there is texture to align) is aligned to the image
with ``cv2.findTransformECC`` (homography), started from the board-to-image homography of
all of the board's OpenCV corners; the corner is the image of the patch's corner. The
template is the board's own raster (``boards.RASTER_PX_PER_SQUARE``), averaged over
TEMPLATE_FACTOR x TEMPLATE_FACTOR blocks: aligned against a raster drawn at another
resolution, the rounding of the marker cells biased the corners by 0.03-0.06 px on
synthetic images; block means keep the cells' edges where they were printed.
``benchmarks/charuco_accuracy.py`` measures OpenCV's corners and the refined ones
against the true projection. Where the alignment does not converge near OpenCV's corner,
the corner is left out and listed, never used at OpenCV's position; so is a corner off
the homography of its board's other refined corners by more than CONSISTENCY_SIGMAS robust
sigmas and CONSISTENCY_FLOOR_PX (a board is a plane; without lens distortion its image is
a homography).

Under lens distortion a board's image is no homography: the consistency test would refuse
good corners near the frame's edges, and the alignment (a homography fitted to a patch the
lens bends) pulls the corners towards the image centre by 0.01-0.04 px (radial mean per
view on the renders of ``benchmarks/calibration_truth.py``, k1 = -0.2, the frame's corners
displaced by 57 px). ``detect_charuco(..., undistort=...)`` takes the camera's lens:
* a function of pixels (undistorted pixels out): the consistency test fits the homography
  to the undistorted refined corners;
* OpenCV's ``(K, dist)`` (``undistorter``, ``distorter``): besides, each corner is refined
  in undistorted pixels -- the start is the board's homography there, the image crop is
  resampled through the lens (a cubic spline: bilinear blurred it), the patch is aligned
  to it and the corner distorted back. This removes the pull: the benchmark's second pass
  (calibrate, detect again in that calibration's lens, calibrate again) measures it.
Without it (the default) nothing changes.
"""

import cv2
import numpy as np
from scipy.ndimage import map_coordinates, spline_filter

from .. import boards
from ..core.distortion import as_distortion, distort
from ..core.distortion import undistort as undistort_normalised
from .align import align_homography, apply
from .aruco import MIN_MARKER_DISTANCE_RATE
from .correspondence import NOT_IMAGED
from .detections import Detections
from .occlusion import frame_reason, hidden_reason, overlaps

CORNER_PATCH_SQUARES = 0.75  # the patch reaches 3/4 of a square around the corner (measured: see the benchmark)
# 12 iterations against a template at half the raster's resolution: as accurate as 40 at
# the full raster and several times faster; a third of the resolution is less accurate
# (benchmarks/charuco_accuracy.py compares the settings).
ECC_ITERATIONS = 12
TEMPLATE_FACTOR = 2          # the template: the board raster averaged over f x f blocks
RESAMPLE_ORDER = 3           # spline order of the undistorted crop (a known lens)
RESAMPLE_PAD = 6             # px of source image around the crop's footprint for the spline
ECC_EPS = 1e-6
MAX_SHIFT_SQUARES = 0.1      # a refined corner further than this from OpenCV's is refused
CONSISTENCY_SIGMAS = 5.0     # a refined corner off its board's homography by more robust sigmas than this ...
CONSISTENCY_FLOOR_PX = 0.1   # ... and by more than this is refused


def _through_lens(K_px, dist, lens):
    """Pixels (N, 2) -> pixels (N, 2): K^-1, ``lens`` on OpenCV's normalised points, K."""
    K = np.asarray(K_px, float)
    d = as_distortion(dist)
    fx, s, u0, fy, v0 = K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2]

    def f(uv):
        uv = np.asarray(uv, float).reshape(-1, 2)
        yn = (uv[:, 1] - v0) / fy
        xn = (uv[:, 0] - u0 - s * yn) / fx
        x, y = lens(np.column_stack([xn, yn]), d).T
        return np.column_stack([fx * x + s * y + u0, fy * y + v0])
    return f


def undistorter(K_px, dist):
    """Pixels (N, 2) -> undistorted pixels (N, 2) of the camera with OpenCV's matrix
    ``K_px`` (skew K[0, 1] included) and distortion ``dist`` (a ``Distortion``, or OpenCV's
    vector k1 k2 p1 p2[ k3[ k4 k5 k6]]): K^-1, Newton's inverse of the lens
    (``core.distortion.undistort``), K. The first pixel's centre at 0, as in K."""
    return _through_lens(K_px, dist, undistort_normalised)


def distorter(K_px, dist):
    """The inverse of ``undistorter``: undistorted pixels (N, 2) -> distorted (measured)
    pixels of the same camera (K^-1, the lens, K)."""
    return _through_lens(K_px, dist, distort)


def _as_lens(undistort):
    """(undistort, distort) pixel functions: a callable gives the first only; OpenCV's
    (K, dist) both, and then the corners are refined in undistorted pixels."""
    if undistort is None or callable(undistort):
        return undistort, None
    K, dist = undistort
    return undistorter(K, dist), distorter(K, dist)


def _undistorted_crop(img, distort_px):
    """resample for ``align_homography``: the image crop seen in undistorted pixels (bilinear)."""
    def crop(box):
        x0, y0, x1, y1 = box
        u, v = np.meshgrid(np.arange(x0, x1, dtype=float), np.arange(y0, y1, dtype=float))
        src = distort_px(np.column_stack([u.ravel(), v.ravel()]))
        # a cubic spline of the source region alone (its prefilter is global otherwise);
        # bilinear blurred the crop and left the corners 0.018 px off against 0.0135
        lo = np.maximum(np.floor(src.min(axis=0)).astype(int) - RESAMPLE_PAD, 0)
        hi = np.minimum(np.ceil(src.max(axis=0)).astype(int) + RESAMPLE_PAD + 1, img.shape[::-1])
        region = spline_filter(np.asarray(img[lo[1]:hi[1], lo[0]:hi[0]], np.float64), order=RESAMPLE_ORDER,
                               mode="nearest")
        out = map_coordinates(region, [src[:, 1] - lo[1], src[:, 0] - lo[0]], order=RESAMPLE_ORDER,
                              mode="nearest", prefilter=False)
        return out.reshape(u.shape).astype(np.float32)
    return crop


def _detector(cvb):
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    params.minMarkerDistanceRate = MIN_MARKER_DISTANCE_RATE
    return cv2.aruco.CharucoDetector(cvb, cv2.aruco.CharucoParameters(), params)


def opencv_corners(img8, board, dictionary):
    """(ids (K,) local to the board, corners (K, 2) px) as CharucoDetector returns them."""
    corners, ids, _, _ = _detector(boards.cv_board(board, dictionary)).detectBoard(img8)
    if ids is None or len(ids) == 0:
        return np.zeros(0, int), np.zeros((0, 2))
    return ids.ravel().astype(int), corners.reshape(-1, 2).astype(np.float64)


class BoardTemplate:
    """The board's own raster (``boards.RASTER_PX_PER_SQUARE``): the alignment is against
    the pixels that were printed (or rendered), so their rounding of the marker cells is no
    bias."""

    def __init__(self, board, dictionary, k=None, factor=None):
        self.k = boards.RASTER_PX_PER_SQUARE if k is None else k
        self.factor = TEMPLATE_FACTOR if factor is None else factor
        self.image, self.margin = boards.board_image(board, dictionary, self.k)
        self.scale = self.k / board["square"]        # full-raster px per board unit
        f = self.factor
        h, w = (d - d % f for d in self.image.shape)
        # f x f means of the raster: its cell edges stay where they were printed
        self.low = self.image[:h, :w].reshape(h // f, f, w // f, f).mean(axis=(1, 3)).astype(self.image.dtype)

    def refine(self, img, corner_xy_board, H_board, distort_px=None):
        """A corner (board coordinates (2,)) refined by ECC of the patch around it;
        ``H_board`` maps board coordinates to pixels. Returns (2,) px or None. With
        ``distort_px`` (a known lens) ``H_board`` maps to undistorted pixels, the patch is
        aligned in the image resampled there, and the corner is distorted back."""
        f = self.factor
        half = f * int(round(CORNER_PATCH_SQUARES * self.k / f))
        cx, cy = (np.asarray(corner_xy_board) + self.margin) * self.scale   # full-raster pixel-edge coordinates
        x0, y0 = f * int(round(cx / f)) - half, f * int(round(cy / f)) - half
        n = 2 * half // f
        T = self.low[y0 // f:y0 // f + n, x0 // f:x0 // f + n] if x0 >= 0 and y0 >= 0 else None
        if T is None or T.shape != (n, n):
            return None
        # template pixel (j, i), centre at integers as OpenCV has it, is the f x f block whose
        # centre is at full-raster edge coordinate x0 + f (j + 1/2) -> board units
        A = np.array([[f / self.scale, 0, (x0 + 0.5 * f) / self.scale - self.margin],
                      [0, f / self.scale, (y0 + 0.5 * f) / self.scale - self.margin], [0, 0, 1]])
        H0 = H_board @ A
        H0 = (H0 / H0[2, 2]).astype(np.float32)
        resample = None if distort_px is None else _undistorted_crop(img, distort_px)
        H = align_homography(T, img, H0, ECC_ITERATIONS, ECC_EPS, resample=resample)
        if H is None:
            return None
        corner = apply(H, (cx - x0) / f - 0.5, (cy - y0) / f - 0.5)
        return corner if distort_px is None else distort_px(corner[None])[0]


def _px_per_square(H, q, square):
    """The image length of one square at board point q (2,) under the homography H."""
    def f(p):
        h = H @ np.array([p[0], p[1], 1.0])
        return h[:2] / h[2]
    c = f(q)
    return 0.5 * (np.linalg.norm(f(q + [square, 0]) - c) + np.linalg.norm(f(q + [0, square]) - c))


def _inconsistent(corners, undistort=None):
    """Ids whose refined corner is off the board's homography fitted to all its refined
    corners (a board is a plane: without lens distortion its image is a homography), the
    corners undistorted by ``undistort`` (pixels -> pixels) first where it is given."""
    if len(corners) < 8:
        return []
    gids = list(corners)
    q = np.array([corners[g][0] for g in gids])
    r = np.array([corners[g][1] for g in gids])
    if undistort is not None:
        r = np.asarray(undistort(r), float).reshape(-1, 2)
    H, _ = cv2.findHomography(q, r, cv2.LMEDS)
    if H is None:
        return []
    h = np.column_stack([q, np.ones(len(q))]) @ H.T
    d = np.linalg.norm(h[:, :2] / h[:, 2:] - r, axis=1)
    limit = max(CONSISTENCY_SIGMAS * 1.4826 * np.median(d), CONSISTENCY_FLOOR_PX)
    return [g for g, e in zip(gids, d) if e > limit]


def detect_charuco(img, laid_out_boards, dictionary, ids_expected, undistort=None) -> Detections:
    """Every board's inner corners: ids as the scene numbers them (``boards.layout``),
    pixels refined by pattern alignment. OpenCV's own corners are in ``det.raw_uv``
    (id: px), for measuring them.

    ``undistort``: the camera's lens, for a distorted image. None (the default): a board's
    image is taken to be a homography. Otherwise a function mapping pixels (K, 2) to
    undistorted pixels (K, 2), or ``(K_px, dist)``, OpenCV's camera matrix and distortion
    coefficients (``undistorter``): the consistency test fits the homography to the
    undistorted refined corners. The returned corners are the
    distorted (measured) pixels either way."""
    undistort, distort_px = _as_lens(undistort)
    img8 = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    det = Detections.empty()
    uv, raw, refused = {}, {}, []
    for b in laid_out_boards:
        local, pts = opencv_corners(img8, b, dictionary)
        if len(local) < 4:
            continue
        board_xy = boards.corners_board(b)[local]
        # with a known lens the start homography is the board's in undistorted pixels
        H, _ = cv2.findHomography(board_xy, pts if distort_px is None else undistort(pts), 0)
        if H is None:
            continue
        scales = [_px_per_square(H, q, b["square"]) for q in board_xy]
        template = BoardTemplate(b, dictionary)
        mine = {}
        for lid, p, q, sq in zip(local, pts, board_xy, scales):
            gid = b["first_corner_id"] + int(lid)
            raw[gid] = p
            r = template.refine(img, q, H, distort_px)
            if r is None or not np.all(np.isfinite(r)) or np.linalg.norm(r - p) > MAX_SHIFT_SQUARES * sq:
                refused.append((gid, "pattern alignment did not converge near OpenCV's corner"))
                continue
            mine[gid] = (q, r)
        for gid in _inconsistent(mine, undistort):
            refused.append((gid, "disagrees with the homography of its board's other corners"))
            del mine[gid]
        uv.update({g: r for g, (_, r) in mine.items()})
    det.ids = [i for i in ids_expected if i in uv]
    det.uv = np.array([uv[i] for i in det.ids], dtype=float).reshape(-1, 2)
    det.excluded = dict(refused)
    det.missing = [i for i in ids_expected if i not in uv and i not in det.excluded]
    det.blobs = np.array(list(raw.values())).reshape(-1, 2)
    det.raw_uv = raw
    det.notes.append(f"OpenCV found {len(raw)} corners on {len(laid_out_boards)} board(s)")
    return det


def explain_charuco(det, ids_expected, pred, shape) -> Detections:
    """``det`` with every corner that is not used given its reason, from the camera fitted
    to the corners found (``pred``, with footprints: each corner's alignment patch and each
    board's outline, ``occlusion``): a corner whose patch another board's image overlaps
    where that board is nearer is hidden (found or not: a found one is dropped); a corner
    not found is not imaged, outside the frame, or its patch cut by the frame edge;
    otherwise OpenCV's detector did not return it. Without a prediction, only the last."""
    hidden, where = {}, {}
    fp = None if pred is None else pred.footprints
    if fp is not None:
        for k, over in enumerate(overlaps(fp)):
            front = [o for o in over if o.order == "front"]
            if front:
                hidden[ids_expected[k]] = hidden_reason(fp, max(front, key=lambda o: o.covered))
            P = fp.target_hull(k)
            why = NOT_IMAGED if len(P) == 0 else frame_reason(P, shape, "alignment patch")
            if why:
                where[ids_expected[k]] = why
    keep = [k for k, i in enumerate(det.ids) if i not in hidden]
    for i in det.ids:
        if i in hidden:
            det.excluded[i] = hidden[i]
    det.ids = [det.ids[k] for k in keep]
    det.uv = det.uv[keep].reshape(-1, 2)
    for i in list(det.missing):
        why = where.get(i) or hidden.get(i)
        if why:
            det.excluded[i] = why
        else:
            det.reasons[i] = "not returned by OpenCV's CharucoDetector (its board's markers around it not decoded)"
    det.missing = [i for i in det.missing if i not in det.excluded]
    return det
