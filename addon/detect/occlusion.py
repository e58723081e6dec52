"""Which target hides which in the image, from a camera model's prediction (pure).

A camera model that knows the targets' shapes (``check.observe``) predicts, for every
declared target whether or not it was detected, its *footprint*: the image of what its
measurement needs (a marker with its quiet zone, a disc, a ChArUco corner's alignment
patch), and the image of every *object* that can hide one (the markers or discs
themselves, or the ChArUco boards), each with its depth along the optical axis at its
outline's points. From these, for every target:

* the objects whose image overlaps its footprint, within the two predictions' error
  bounds, and for each whether it lies in front of the target, behind it, or at its
  depth, with the share of the footprint it covers (``overlaps``);
* the order is decided where the two images overlap: a planar object's inverse depth is
  an affine function of its image coordinates (exactly so under a pinhole camera, to
  first order under lens distortion), fitted to its outline's points and compared at the
  overlap's vertices. Comparing centres instead would misorder two large tilted boards.

Polygons are (K, 2) arrays of pixels (u right, v down, the first pixel's centre at 0),
convex, in either orientation on input; this module's own outputs are counter-clockwise
in (u, v) as numbers go (clockwise as the image shows them).
"""

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial import cKDTree

SAME_DEPTH = 1e-3        # inverse depths closer than this, relative: the same surface (or touching)
TOUCH_AREA_PX2 = 1e-6    # an intersection smaller than this is a touch, not an overlap
GROW_SIDES = 16          # the disc a polygon is grown by (Minkowski sum), as a polygon


@dataclass
class Footprints:
    """What a camera model predicts of every target's and object's image (module docstring)."""

    target_px: np.ndarray         # (N, K, 2) each target's footprint outline, px; NaN: not imaged
    target_depth: np.ndarray      # (N, K) depth along the optical axis at those points (any unit, > 0)
    object_px: np.ndarray         # (M, J, 2) each object's outline, px; NaN: not imaged
    object_depth: np.ndarray      # (M, J)
    target_object: np.ndarray     # (N,) the object each target lies on (never hidden by its own), -1: none
    object_names: list            # (M,) how a reason names an object: "marker 7", "board 1"
    target_err_px: np.ndarray     # (N,) bound on each footprint's position error, px
    object_err_px: np.ndarray     # (M,)
    _planes: dict = field(default_factory=dict, repr=False)     # derived hulls and planes, computed once

    @classmethod
    def of_targets(cls, px, depth, err_px, names):
        """Footprints where the targets are the objects (markers, discs)."""
        px, depth = np.asarray(px, float), np.asarray(depth, float)
        err = np.asarray(err_px, float)
        return cls(px, depth, px, depth, np.arange(len(px)), list(names), err, err)

    def target_hull(self, k):
        key = ("th", k)
        if key not in self._planes:
            self._planes[key] = hull(self.target_px[k])
        return self._planes[key]

    def object_hull(self, j):
        if self.object_px is self.target_px:        # the targets are the objects (``of_targets``)
            return self.target_hull(j)
        key = ("oh", j)
        if key not in self._planes:
            self._planes[key] = hull(self.object_px[j])
        return self._planes[key]

    def plane(self, which, k):
        """(3,) a, b, c of 1/depth = a u + b v + c for target (``which`` "t") or object ("o") k."""
        key = (which, k)
        if key not in self._planes:
            px, z = (self.target_px, self.target_depth) if which == "t" else (self.object_px, self.object_depth)
            self._planes[key] = inverse_depth_plane(px[k], z[k])
        return self._planes[key]


@dataclass
class Overlap:
    """One object whose image overlaps a target's footprint."""

    obj: int             # the object's index
    order: str           # "front" (the object is nearer: it hides the target), "behind" or "same"
    covered: float       # share of the footprint's area the object's image covers (0: within the bounds only)


# --------------------------------------------------------------------------- polygons

def hull(points) -> np.ndarray:
    """The convex hull (K, 2) of points (N, 2), counter-clockwise; NaN points are dropped.
    Empty (0, 2) for fewer than 3 points or none in general position. (OpenCV's, in
    float32: 1e-4 px at image coordinates, far below any bound it is compared with.)"""
    p = np.asarray(points, float).reshape(-1, 2)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 3:
        return np.zeros((0, 2))
    h = cv2.convexHull(p.astype(np.float32)).reshape(-1, 2).astype(np.float64)
    if len(h) < 3 or area(h) == 0:
        return np.zeros((0, 2))
    return _ccw(h)


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _signed_area(P) -> float:
    """The shoelace area, positive for a counter-clockwise polygon (K, 2)."""
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(x[:-1] @ y[1:] - x[1:] @ y[:-1] + x[-1] * y[0] - x[0] * y[-1])


def area(P) -> float:
    P = np.asarray(P, float).reshape(-1, 2)
    return abs(_signed_area(P)) if len(P) >= 3 else 0.0


def convex_overlap(P, Q, margin=0.0) -> bool:
    """Whether two convex polygons (K, 2) overlap or come within ``margin`` of each other
    (separating-axis test on their edge normals: with a margin it is Q grown by it along
    those axes, at a corner up to 41 % farther than a round growth)."""
    P, Q = np.asarray(P, float), np.asarray(Q, float)
    if len(P) == 0 or len(Q) == 0:
        return False
    e = np.concatenate([np.roll(P, -1, axis=0) - P, np.roll(Q, -1, axis=0) - Q])
    n = np.column_stack([-e[:, 1], e[:, 0]])
    length = np.linalg.norm(n, axis=1)
    n, length = n[length > 0], length[length > 0]
    a, b = P @ n.T, Q @ n.T                                   # (K, axes)
    gap = margin * length
    return not bool(((a.max(axis=0) + gap < b.min(axis=0)) | (b.max(axis=0) + gap < a.min(axis=0))).any())


def clip(P, Q) -> np.ndarray:
    """The intersection of convex polygons P and Q (Sutherland-Hodgman, Q the clipper),
    counter-clockwise; (0, 2) when they do not overlap."""
    P, Q = _ccw(P), _ccw(Q)
    out = list(P)
    for k in range(len(Q)):
        if not out:
            break
        a, b = Q[k], Q[(k + 1) % len(Q)]
        src, out = out, []
        for m in range(len(src)):
            p, q = src[m], src[(m + 1) % len(src)]
            fp, fq = _cross(a, b, p), _cross(a, b, q)
            if fp >= 0:
                out.append(p)
            if (fp >= 0) != (fq >= 0):
                out.append(p + fp / (fp - fq) * (q - p))
    out = np.array(out).reshape(-1, 2)
    return out if len(out) >= 3 and _signed_area(out) > 0 else np.zeros((0, 2))   # touching only: none


def _ccw(P):
    P = np.asarray(P, float).reshape(-1, 2)
    return P[::-1] if len(P) >= 3 and _signed_area(P) < 0 else P


def grow(P, px) -> np.ndarray:
    """Convex polygon P grown outwards by ``px`` (its Minkowski sum with a disc of that
    radius, the disc a GROW_SIDES-gon around it: at most 2 % farther out)."""
    P = np.asarray(P, float).reshape(-1, 2)
    if len(P) == 0 or px <= 0:
        return P
    a = 2 * np.pi * (np.arange(GROW_SIDES) + 0.5) / GROW_SIDES
    disc = (px / np.cos(np.pi / GROW_SIDES)) * np.column_stack([np.cos(a), np.sin(a)])
    return hull((P[:, None, :] + disc[None]).reshape(-1, 2))


def shrink(P, px) -> np.ndarray:
    """Convex polygon P with every edge moved inwards by ``px``; (0, 2) where it vanishes."""
    P = _ccw(P)
    if len(P) < 3 or px <= 0:
        return P
    out = P
    for k in range(len(P)):
        a, b = P[k], P[(k + 1) % len(P)]
        length = float(np.linalg.norm(b - a))
        if length == 0:
            continue
        e = (b - a) / length
        n = np.array([-e[1], e[0]])                           # inwards for a counter-clockwise polygon
        a2 = a + px * n
        far = 4 * (np.ptp(P, axis=0).max() + px)              # the half-plane, as a quad beyond the polygon
        big = np.array([a2 - far * e, a2 + far * e, a2 + far * e + far * n, a2 - far * e + far * n])
        out = clip(out, big)
        if len(out) == 0:
            return out
    return out


def inverse_depth_plane(px, depth) -> np.ndarray:
    """(3,) a, b, c with 1/depth = a u + b v + c, fitted to an outline's points (K, 2) and
    depths (K,) by least squares (exact for a planar outline under a pinhole camera)."""
    px, depth = np.asarray(px, float).reshape(-1, 2), np.asarray(depth, float).ravel()
    ok = np.isfinite(px).all(axis=1) & np.isfinite(depth) & (depth > 0)
    if ok.sum() < 3:
        return np.array([0.0, 0.0, 1.0 / np.median(depth[ok])]) if ok.any() else np.full(3, np.nan)
    A = np.column_stack([px[ok], np.ones(ok.sum())])
    return np.linalg.lstsq(A, 1.0 / depth[ok], rcond=None)[0]


def _inverse_depth(plane, pts):
    return pts @ plane[:2] + plane[2]


# --------------------------------------------------------------------------- occlusion

def _bounds(px):
    """Centres (N, 2) and radii (N,) of circles around each outline (NaN-free ones only)."""
    ok = np.isfinite(px).all(axis=(1, 2))
    centre = np.where(ok[:, None], np.nanmean(np.where(ok[:, None, None], px, 0.0), axis=1), 0.0)
    radius = np.where(ok, np.linalg.norm(np.where(ok[:, None, None], px, 0.0) - centre[:, None], axis=2).max(axis=1),
                      0.0)
    return centre, radius, ok


def order_at(fp: Footprints, k, j, region) -> str:
    """Whether object j lies in front of target k, behind it or at its depth, where their
    images share ``region`` (a polygon)."""
    pts = np.asarray(region, float).reshape(-1, 2)
    pts = np.vstack([pts, pts.mean(axis=0, keepdims=True)])
    it = _inverse_depth(fp.plane("t", k), pts)
    io = _inverse_depth(fp.plane("o", j), pts)
    d = float(np.mean(io - it) / np.mean(np.abs(it)))
    if not np.isfinite(d) or abs(d) <= SAME_DEPTH:
        return "same"
    return "front" if d > 0 else "behind"       # a larger inverse depth is nearer


def overlaps(fp: Footprints, extra_px=0.0) -> list:
    """For every target k, [Overlap] for each object (not its own) whose image, grown by the
    two predictions' error bounds and ``extra_px``, meets the target's footprint; an
    unimaged target has none."""
    N = len(fp.target_px)
    tc, tr, tok = _bounds(fp.target_px)
    oc, orad, ook = _bounds(fp.object_px)
    out = [[] for _ in range(N)]
    if not tok.any() or not ook.any():
        return out
    oidx = np.flatnonzero(ook)
    tree = cKDTree(oc[oidx])
    reach = float(orad[oidx].max() + np.max(fp.object_err_px[oidx], initial=0.0))
    for k in np.flatnonzero(tok):
        P = fp.target_hull(k)
        if len(P) == 0:
            continue
        cands = tree.query_ball_point(tc[k], tr[k] + reach + fp.target_err_px[k] + extra_px)
        for c in sorted(cands):
            j = int(oidx[c])
            if j == fp.target_object[k]:
                continue
            tol = float(fp.target_err_px[k] + fp.object_err_px[j] + extra_px)
            if np.linalg.norm(tc[k] - oc[j]) > tr[k] + orad[j] + tol:
                continue
            Q = fp.object_hull(j)
            if len(Q) == 0 or not convex_overlap(P, Q, tol):
                continue
            inter = clip(P, Q)
            a = area(inter)
            region = inter if a > TOUCH_AREA_PX2 else clip(P, grow(Q, tol))
            if len(region) == 0:
                region = np.vstack([P, Q])
            out[k].append(Overlap(j, order_at(fp, k, j, region), a / max(area(P), TOUCH_AREA_PX2)))
    return out


def frame_reason(P, shape, part) -> str | None:
    """Why a footprint (an image polygon) cannot be used whole in a frame of ``shape`` (H, W):
    "outside the frame" where it lies wholly beyond the pixels' edges, "its ``part`` is cut
    by the frame edge" where it leaves the span of the pixel centres (0 to W - 1, 0 to
    H - 1), else None."""
    H, W = shape
    if P[:, 0].max() < -0.5 or P[:, 1].max() < -0.5 or P[:, 0].min() > W - 0.5 or P[:, 1].min() > H - 0.5:
        return "outside the frame"
    if P.min() < 0 or P[:, 0].max() > W - 1 or P[:, 1].max() > H - 1:
        return f"its {part} is cut by the frame edge"
    return None


def hidden_reason(fp: Footprints, overlap: Overlap, core=None) -> str:
    """"hidden by N" where the nearer object covers all of the target's ``core`` (a polygon:
    what must be seen; default its whole footprint), else "partly hidden by N"."""
    name = fp.object_names[overlap.obj]
    if core is not None and len(core):
        Q = fp.object_hull(overlap.obj)
        full = area(clip(core, Q)) >= (1 - 1e-6) * area(core)
    else:
        full = overlap.covered >= 1 - 1e-6
    return f"hidden by {name}" if full else f"partly hidden by {name}"
