"""Bright components of a black-background image and their intensity-weighted centroids.

The background is black (0), so no background term is needed. Each component's pixels
are grown by a ring (``RING_PX``) so that the anti-aliased rim below the threshold is
counted: the centroid of the whole blurred disc is the centroid of the disc. A component
touching the frame edge (within ``EDGE_MARGIN_PX``) is cut by it and rejected.
"""

from dataclasses import dataclass

import cv2
import numpy as np

THRESHOLD = 0.25     # of full white: a component's core; the rim is taken in by the ring
MIN_AREA_PX = 4      # smaller components are noise, not targets
RING_PX = 2          # the rim: a symmetric pixel filter spreads an edge over about 1.5 px
EDGE_MARGIN_PX = 1   # a component this close to the frame edge may be cut by it


@dataclass
class Components:
    """Bright components: one row per component of at least MIN_AREA_PX pixels."""

    centroids: np.ndarray    # (M, 2) px, intensity-weighted, rim included
    areas: np.ndarray        # (M,) pixels above the threshold
    boxes: np.ndarray        # (M, 4) x0, y0, x1, y1 (exclusive) of the pixels above the threshold
    at_edge: np.ndarray      # (M,) bool: within EDGE_MARGIN_PX of the frame edge, so maybe cut by it


def find_components(img, threshold=THRESHOLD, min_area=MIN_AREA_PX) -> Components:
    """Every bright component with its centroid, area, box and whether the frame edge may
    cut it (such a component's centroid is biased; it is kept so that its target can be
    reported, never used)."""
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


def find_blobs(img, threshold=THRESHOLD, min_area=MIN_AREA_PX):
    """Intensity-weighted centroids (M, 2) of the bright components clear of the frame
    edge, and their areas (M,)."""
    c = find_components(img, threshold, min_area)
    keep = ~c.at_edge
    return c.centroids[keep], c.areas[keep]
