"""Render only what the targets cover: the regions of the frame to render, and the coarse
pass that proves nothing lies outside them (pure).

The targets are emissive on a black world with no bounces, so a pixel that no target's
image reaches (through Cycles' pixel filter, FILTER_REACH_PX) is exactly 0 in a whole-frame
render. Rendering the regions that hold every target's image, each with Cycles' render
border cropped to it, and leaving the rest 0 therefore gives the whole frame's pixels:
the same samples per pixel, seeded per pixel (``tests/blender/test_regions.py`` holds the
composite to a whole-frame render byte for byte).

Regions. Each target's footprint is its outline (``target_geometry``: a disc's circle, a
marker with its quiet zone, a ChArUco board with its margin) projected through the camera
Blender renders, read back, lens included, its bounding box grown by MARGIN_PX (the
filter's reach, and the bulge of a distorted edge between its outline points).
The boxes' union is cut into disjoint boxes (crowded targets' boxes overlap, and their
bounding box can be most of the frame); then regions are merged where rendering their
bounding box costs less than rendering them, each render costing its pixels plus an
overhead of OVERHEAD_PX pixels (``plan``).

Where it applies (``whole_frame_reason``): Cycles with the targets emissive on the black
world. Workbench renders a whole frame in about the time of one region's overhead, so it
renders whole frames.

Coarse pass. The whole frame at COARSE_PERCENT of its resolution and COARSE_SAMPLES
samples: a coarse pixel brighter than ESCAPE_LEVEL more than COARSE_GROW_PX coarse pixels
outside every region means something bright lies where no target was predicted (a camera
or a target placed wrong), and the check fails, showing where. A dataset view, whose
scene holds the declared targets alone, has no coarse pass: there a region whose edge
pixels are lit (``touches_edge``: a footprint predicted too small) is rendered again as a
whole frame.
"""

import math
from dataclasses import dataclass

import numpy as np

from .. import target_geometry
from ..core.frames import project_to_pixels

FILTER_REACH_PX = 0.75   # Cycles' Blackman-Harris filter, 1.5 px wide: a sample lands within 0.75 px
BULGE_PX = 2             # what a lens-bent edge may bulge past the chord between two outline points
MARGIN_PX = math.ceil(FILTER_REACH_PX) + BULGE_PX   # 3 px
OUTLINE_POINTS_DISTORTED = 8   # points per marker or board edge under a lens
BLUR_CIRCLE_POINTS = 16        # points ringing each outline point's blur circle (camera.aperture)
# A region's render costs about as much as this many more pixels: with persistent data on
# (``blender.render.render_regions``) a render call's fixed cost is 1.7 ms (seed-exp1) to
# 5 ms (closerange-aruco's 120 textured markers), and a black pixel at the default sampling
# about 2 us (seed-exp1's 2600 x 2600 frame in 13.5 s); benchmarks/render_efficiency.py
# measures the whole on every scene.
OVERHEAD_PX = 2500
COARSE_PERCENT = 25
COARSE_SAMPLES = 4
COARSE_GROW_PX = 2       # coarse pixels a region is grown by: the coarse pass's own filter reach
ESCAPE_LEVEL = 1e-3      # of full white: brighter than this is something emitting


def target_boxes(sc, iop, eop, dist=None) -> np.ndarray:
    """(M, 4) int [x0, y0, x1, y1) pixel boxes (x1, y1 exclusive), one per imaged target
    (per board for ChArUco), grown by MARGIN_PX and clipped to the frame; a target with a
    point behind the camera or beyond the lens's fold gets the whole frame (its image is
    not bounded by its outline's).

    With an aperture (``sc.aperture``, ``dltlab.lens``) a target's image is its outline's
    blurred by each point's blur circle: every outline point becomes BLUR_CIRCLE_POINTS
    points whose chief rays ring its blur circle (``lens.blur_circle_points``, on a polygon
    that holds the circle), projected through the same camera, so the box grows by the blur
    circle's radius in pixels, lens distortion and skew included, before MARGIN_PX."""
    per_edge = 1 if dist is None else OUTLINE_POINTS_DISTORTED
    if sc.target_kind == "charuco":
        outlines = target_geometry.board_outlines(sc, per_edge)
    else:
        outlines = target_geometry.target_outlines(sc, per_edge)
    if sc.aperture is not None:
        from .. import lens

        n, k = outlines.shape[:2]
        A = lens.aperture_diameter(sc.aperture["f_number"], iop.cx)
        ring = lens.blur_circle_points(outlines.reshape(-1, 3), eop, A, sc.aperture["focus_distance"],
                                       BLUR_CIRCLE_POINTS, circumscribe=True)
        outlines = ring.reshape(n, k * BLUR_CIRCLE_POINTS, 3)
    W, H = sc.width_px, sc.height_px
    n, k = outlines.shape[:2]
    p = project_to_pixels(outlines.reshape(-1, 3), iop, eop, W, H, sc.pitch_mm, dist)
    uv = p.uv.reshape(n, k, 2)
    front = p.in_front.reshape(n, k)
    boxes = []
    for t in range(n):
        if not front[t].any():
            continue                                   # wholly behind the camera: never imaged
        if not (front[t].all() and np.isfinite(uv[t]).all()):
            boxes.append([0, 0, W, H])
            continue
        lo, hi = uv[t].min(0), uv[t].max(0)
        # pixel centres at integers: pixel j spans [j - 0.5, j + 0.5]
        x0, y0 = math.floor(lo[0] + 0.5 - MARGIN_PX), math.floor(lo[1] + 0.5 - MARGIN_PX)
        x1, y1 = math.ceil(hi[0] + 0.5 + MARGIN_PX), math.ceil(hi[1] + 0.5 + MARGIN_PX)
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(W, x1), min(H, y1)
        if x1 > x0 and y1 > y0:
            boxes.append([x0, y0, x1, y1])
    return np.array(boxes, dtype=int).reshape(-1, 4)


def _area(b):
    return (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])


def _union(a, b):
    return np.concatenate([np.minimum(a[..., :2], b[..., :2]), np.maximum(a[..., 2:], b[..., 2:])], axis=-1)


@dataclass(frozen=True)
class Plan:
    """What the region path renders: ``regions`` (R, 4) the boxes rendered, which may
    overlap; ``boxes`` (M, 4) the targets' boxes (``target_boxes``); ``owner`` (M,) the
    region whose render supplies each box's pixels to the composite. Boxes that overlap
    share their owner, so no two owners' boxes overlap and every pixel of the composite
    comes from one render."""
    regions: np.ndarray
    boxes: np.ndarray
    owner: np.ndarray

    def __len__(self):
        return len(self.regions)


def _overlap(a, b):
    return (np.minimum(a[..., 2], b[..., 2]) > np.maximum(a[..., 0], b[..., 0])) & \
           (np.minimum(a[..., 3], b[..., 3]) > np.maximum(a[..., 1], b[..., 1]))


def plan(boxes, overhead_px=OVERHEAD_PX) -> Plan:
    """The regions to render for ``boxes``. Boxes that overlap, directly or through others,
    form a group, and a group is rendered whole, in one region holding its bounding box:
    a render border through a target would change that target's pixels, since Cycles'
    adaptive sampling marks a pixel's neighbours unconverged with it. Groups' regions may
    overlap; each supplies only its own boxes' pixels (``Plan``), so a crowd does not
    become one box round it. Then, greedily, the two regions whose bounding box saves the
    most (area(a) + area(b) + overhead - area(a U b) > 0) become one, until none saves
    anything. Deterministic (ties by index)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    b = np.asarray(boxes, dtype=np.int64).reshape(-1, 4)
    if not len(b):
        return Plan(b.copy(), b.copy(), np.zeros(0, int))
    _, group = connected_components(csr_matrix(_overlap(b[:, None], b[None])), directed=False)
    # groups numbered by their first box, so the plan does not depend on scipy's labelling
    first = {g: k for k, g in reversed(list(enumerate(group)))}
    order = sorted(first, key=first.get)
    group = np.array([order.index(g) for g in group])
    r = np.array([[*b[group == g, :2].min(0), *b[group == g, 2:].max(0)] for g in range(len(order))])
    owner = group.copy()
    while len(r) > 1:
        u = _union(r[:, None], r[None])
        gain = (_area(r)[:, None] + _area(r)[None] + overhead_px - _area(u)).astype(float)
        gain[np.tril_indices(len(r))] = -np.inf
        i, j = np.unravel_index(int(np.argmax(gain)), gain.shape)
        if not gain[i, j] > 0:
            break
        r[i] = u[i, j]
        r = np.delete(r, j, axis=0)
        owner = np.where(owner == j, i, owner)
        owner = np.where(owner > j, owner - 1, owner)
    return Plan(r.astype(int), b.astype(int), owner.astype(int))


def _rects(regions):
    return np.asarray(regions.regions if isinstance(regions, Plan) else regions).reshape(-1, 4)


def cost_px(regions, overhead_px=OVERHEAD_PX) -> float:
    """The plan's (or boxes') cost in pixel-equivalents: its pixels plus an overhead per region."""
    r = _rects(regions)
    return float(_area(r).sum() + overhead_px * len(r))


def share(regions, width_px, height_px) -> float:
    """The plan's rendered pixels (a pixel in two regions counted twice) over the frame's."""
    return float(_area(_rects(regions)).sum()) / (width_px * height_px)


def _boxes(boxes):
    return np.asarray(boxes.boxes if isinstance(boxes, Plan) else boxes).reshape(-1, 4)


def escaped(coarse, boxes, width_px, height_px) -> np.ndarray:
    """(K, 2) full-frame pixel positions (u, v) of the coarse pixels brighter than
    ESCAPE_LEVEL outside every target's box (a ``Plan``'s, or (M, 4) boxes) grown by
    COARSE_GROW_PX coarse pixels: the composite takes nothing from outside them. ``coarse``:
    the coarse pass's image (h, w), floats of full white 1."""
    h, w = coarse.shape
    sx, sy = width_px / w, height_px / h
    inside = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in _boxes(boxes):
        cx0, cy0 = max(0, math.floor(x0 / sx) - COARSE_GROW_PX), max(0, math.floor(y0 / sy) - COARSE_GROW_PX)
        cx1, cy1 = min(w, math.ceil(x1 / sx) + COARSE_GROW_PX), min(h, math.ceil(y1 / sy) + COARSE_GROW_PX)
        inside[cy0:cy1, cx0:cx1] = True
    ys, xs = np.nonzero((coarse > ESCAPE_LEVEL) & ~inside)
    return np.column_stack([(xs + 0.5) * sx - 0.5, (ys + 0.5) * sy - 0.5])


EDGE_REASON = ("a target's image reached the edge of its region (its footprint was predicted too small), so "
               "the whole frame was rendered")


def whole_frame_reason(sc):
    """None where the region path gives the whole frame's pixels; else why the whole frame
    is rendered (the report and the docs quote it)."""
    if sc.engine != "CYCLES":
        return (f"{sc.engine} renders a whole frame in about the time of one region's overhead: the region "
                "path is for Cycles")
    if sc.material == "printed":
        return ("printed targets lie on a lit background plane, so no pixel of the frame is black: the region "
                "path is for emissive targets on the black world")
    return None


def touches_edge(frame, boxes, level=ESCAPE_LEVEL) -> bool:
    """Whether the composite ``frame`` (H, W; full white 1 or the dtype's maximum) is
    brighter than ``level`` on the edge of the targets' boxes' union (a ``Plan``'s, or
    (M, 4) boxes; not on the frame's own edge): a target's image reached the border of
    what was composited, so it may go on past it."""
    f = np.asarray(frame)
    top = np.iinfo(f.dtype).max if np.issubdtype(f.dtype, np.integer) else 1.0
    H, W = f.shape[:2]
    inside = np.zeros((H + 2, W + 2), bool)
    for x0, y0, x1, y1 in _boxes(boxes):
        inside[y0 + 1:y1 + 1, x0 + 1:x1 + 1] = True
    inside[0, :] = inside[-1, :] = inside[:, 0] = inside[:, -1] = True    # the frame's edge is no border
    c = inside[1:-1, 1:-1]
    edge = c & ~(inside[:-2, 1:-1] & inside[2:, 1:-1] & inside[1:-1, :-2] & inside[1:-1, 2:])
    return bool(edge.any() and f[edge].max() > level * top)


MAX_SWEEP_STEP_PX = 1.0   # a moving camera's boxes are taken at poses this close in the image


def swept_boxes(sc, iop, eop, dist, motion) -> np.ndarray:
    """``target_boxes`` of a camera moving through its shutter (``dltlab.motion``; None: a
    still camera): the boxes at poses across the shutter interval, close enough that no
    target's image moves more than MAX_SWEEP_STEP_PX between two of them, so that their
    boxes (grown by MARGIN_PX) overlap and ``plan`` renders each target's whole trail."""
    if motion is None:
        return target_boxes(sc, iop, eop, dist)
    from ..core import Eop
    from ..core.rotation import opk_from_rotation
    from ..motion import pose_at, project_through

    h = motion.shutter_s / 2
    steps = 8
    while True:
        t = np.linspace(-h, h, steps + 1)
        C, R = pose_at(motion, eop, t)
        uv = project_through(sc.points, iop, eop, C, R, sc.width_px, sc.height_px, sc.pitch_mm, dist)
        step = np.linalg.norm(np.diff(uv, axis=0), axis=2)
        if steps >= 4096 or not np.nanmax(step, initial=0.0) > MAX_SWEEP_STEP_PX:
            break
        steps *= 2
    eops = [Eop(*c.tolist(), *(float(a) for a in opk_from_rotation(r))) for c, r in zip(C, R)]
    return np.concatenate([target_boxes(sc, iop, e, dist) for e in eops]).reshape(-1, 4)
