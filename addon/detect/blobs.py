"""Bright components of a black-background image and their intensity-weighted centroids.

The background is black (0), so no background term is needed. Each component's pixels
are grown by a ring (``RING_PX``) so that the anti-aliased rim below the threshold is
counted: the centroid of the whole blurred disc is the centroid of the disc. A component
touching the frame edge (within ``EDGE_MARGIN_PX``) is cut by it and rejected.

Printed discs (``dark_surround``): a white dot printed on a black ring, on a lit background
that has bright patches of its own. A component is a dot only where its surround (the
pixels of its window outside the grown rim) is dark: their median under
DARK_SURROUND_RATIO of the component's own bright level. The centroid then weighs each
pixel by the share of it the dot covers: its excess over that surround (the black print
is not 0) over the dot's own lit level there, a plane fitted to the dot's interior (the
component eroded by INTERIOR_ERODE_PX, clear of the blurred rim). A light at a finite distance
lights a dot unevenly, and weighing by the level pulled its centroid towards the light by
0.04 px RMS on tests/data/small-discs.json under an area light.
"""

from dataclasses import dataclass

import cv2
import numpy as np

THRESHOLD = 0.25     # of full white: a component's core; the rim is taken in by the ring
MIN_AREA_PX = 4      # smaller components are noise, not targets
RING_PX = 2          # the rim: a symmetric pixel filter spreads an edge over about 1.5 px
EDGE_MARGIN_PX = 1   # a component this close to the frame edge may be cut by it
# a printed black ring is 0.04 / 0.8 = 5 % of its white dot (``blender.targets``); the textured
# background around a patch of its own above the threshold at least 22 % of it (its least albedo
# 0.08 against the most, 0.36)
DARK_SURROUND_RATIO = 0.15


@dataclass
class Components:
    """Bright components: one row per component of at least MIN_AREA_PX pixels."""

    centroids: np.ndarray    # (M, 2) px, intensity-weighted, rim included
    areas: np.ndarray        # (M,) pixels above the threshold
    boxes: np.ndarray        # (M, 4) x0, y0, x1, y1 (exclusive) of the pixels above the threshold
    at_edge: np.ndarray      # (M,) bool: within EDGE_MARGIN_PX of the frame edge, so maybe cut by it


def find_components(img, threshold=THRESHOLD, min_area=MIN_AREA_PX, dark_surround=False) -> Components:
    """Every bright component with its centroid, area, box and whether the frame edge may
    cut it (such a component's centroid is biased; it is kept so that its target can be
    reported, never used). ``dark_surround``: only the components on a dark surround, their
    centroids above it (module docstring)."""
    mask = (img > threshold).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    H, W = img.shape
    ring = np.ones((2 * RING_PX + 1, 2 * RING_PX + 1), np.uint8)
    pad = RING_PX + 1
    out, areas, boxes, edge = [], [], [], []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if area < min_area:
            continue
        x0, y0, x1, y1 = max(0, x - pad), max(0, y - pad), min(W, x + w + pad), min(H, y + h + pad)
        win = img[y0:y1, x0:x1]
        lab = labels[y0:y1, x0:x1]
        grown = cv2.dilate((lab == k).astype(np.uint8), ring).astype(bool)
        sel = (lab == k) | (grown & (lab == 0))
        if dark_surround:
            floor = float(np.median(win[~sel])) if (~sel).any() else np.inf
            if not floor < DARK_SURROUND_RATIO * float(np.percentile(win[lab == k], 90)):
                continue            # a bright patch of the background, not a printed dot
            wgt = np.where(sel, _coverage(win, lab == k, floor), 0.0).astype(np.float64)
        else:
            wgt = np.where(sel, win, 0.0).astype(np.float64)
        s = wgt.sum()
        yy, xx = np.mgrid[y0:y1, x0:x1]
        out.append(((wgt * xx).sum() / s, (wgt * yy).sum() / s))
        areas.append(area)
        boxes.append((x, y, x + w, y + h))
        edge.append(bool(x <= EDGE_MARGIN_PX or y <= EDGE_MARGIN_PX or x + w >= W - EDGE_MARGIN_PX
                         or y + h >= H - EDGE_MARGIN_PX))
    return Components(np.array(out, dtype=float).reshape(-1, 2), np.array(areas, dtype=float),
                      np.array(boxes, dtype=float).reshape(-1, 4), np.array(edge, dtype=bool))


MIN_INTERIOR_PX = 6   # fewer interior pixels fit no plane of the dot's lit level: its mean stands in
# a pixel this far inside the threshold's contour (itself inside the dot's edge) is clear of
# the pixel filter's 0.75 px reach; eroding by RING_PX instead left a small dot so few
# interior pixels that the plane's noise moved its centre
INTERIOR_ERODE_PX = 1


def _coverage(win, comp, floor):
    """The share of each pixel of ``win`` that a printed dot (component ``comp``, on a
    surround at ``floor``) covers: (level - floor) / (the dot's lit level there - floor),
    that lit level a least-squares plane through the dot's interior (module docstring)."""
    k = 2 * INTERIOR_ERODE_PX + 1
    inner = cv2.erode(comp.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    excess = win.astype(np.float64) - floor
    yy, xx = np.mgrid[0:win.shape[0], 0:win.shape[1]]
    if inner.sum() >= MIN_INTERIOR_PX:
        A = np.column_stack([np.ones(inner.sum()), xx[inner], yy[inner]])
        a, b, c = np.linalg.lstsq(A, excess[inner], rcond=None)[0]
        lit = a + b * xx + c * yy
    else:
        lit = np.full(win.shape, excess[comp].mean())
    return np.maximum(excess, 0.0) / np.maximum(lit, 1e-6)


def find_blobs(img, threshold=THRESHOLD, min_area=MIN_AREA_PX):
    """Intensity-weighted centroids (M, 2) of the bright components clear of the frame
    edge, and their areas (M,)."""
    c = find_components(img, threshold, min_area)
    keep = ~c.at_edge
    return c.centroids[keep], c.areas[keep]
