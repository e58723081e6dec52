"""How a dataset's views cover the frame: ``dataset.json``'s ``coverage`` and ``coverage.png``.

The frame is split into nx x ny cells (``--cells``, 8 x 6 by default) of equal size; pixel
(u, v) (the first pixel's centre at 0, the frame spanning -0.5 .. W - 0.5) falls in cell
floor((u + 0.5) nx / W), floor((v + 0.5) ny / H). An **observation** is a target a view's
truth marks visible (``views/NNNNNN.json``: in front and inside the frame, the one
visibility rule of ``core.frames.project_to_pixels``) at its true projection; the
calibration planner (``calibration_poses``) counts by the same rule and besides drops a
target seen beyond its FACING_DEG, which the truth still marks visible. Where a detector
misses a target at the frame's edge (a ChArUco corner whose pattern the edge cuts), the
detections cover less: ``benchmarks/calibration_views.py`` reports both.

``summary``: {"cells": [nx, ny], "share": the share of cells observed at least once,
"min_per_cell", "median_per_cell": over all cells, observations}. ``dltlab dataset`` writes
it into dataset.json and draws coverage.png when every view is present; ``dltlab dataset
verify`` recomputes it from the views' truth.
"""

import numpy as np

from ..atomic import write_with
from ..errors import SetupError
from .calibration_poses import cell_counts

PANEL_BOX_PX = 720          # the heat map fits in this square, the frame's aspect kept
MARGIN_LEFT, MARGIN_TOP, MARGIN_BOTTOM, MARGIN_RIGHT = 84, 78, 84, 120
BAR_GAP, BAR_WIDTH = 24, 22
EMPTY_BGR = (60, 20, 200)   # a cell no view observes: red, off the colour scale


def observations(truth, ids=None):
    """(n, 2) px: the true projections a view's truth marks visible (of the targets
    ``ids`` only, when given)."""
    uv = [(t["u"], t["v"]) for t in truth["targets"] if t["visible"] and (ids is None or t["id"] in ids)]
    return np.array(uv, float).reshape(-1, 2)


def frame_size(truths):
    """(W, H) of the views' frame (every view has the scene's)."""
    return truths[0]["opencv"]["width"], truths[0]["opencv"]["height"]


def counts(truths, cells):
    """(ny, nx) int: observations per cell over every view."""
    W, H = frame_size(truths)
    return cell_counts([observations(t) for t in truths], W, H, cells)


def summary(c):
    """The coverage dict of per-cell counts ``c`` (ny, nx) (module docstring)."""
    ny, nx = c.shape
    return {"cells": [int(nx), int(ny)], "share": float((c > 0).mean()), "min_per_cell": int(c.min()),
            "median_per_cell": float(np.median(c))}


def of_views(truths, cells):
    return summary(counts(truths, cells))


def draw(c, footprints, width_px, height_px, title=""):
    """The figure (BGR uint8): observations per cell on a linear scale with each cell's
    count written in it, empty cells red, and the outline of the union of ``footprints``
    (convex hulls (k, 2) px: ``footprints``)."""
    import cv2

    from ..figures import _colours, _linear_ticks, _text, _vertical_text

    ny, nx = c.shape
    s = PANEL_BOX_PX / max(width_px, height_px)
    w, h = max(1, round(width_px * s)), max(1, round(height_px * s))
    fw, fh = MARGIN_LEFT + w + BAR_GAP + BAR_WIDTH + MARGIN_RIGHT, MARGIN_TOP + h + MARGIN_BOTTOM
    img = np.full((fh, fw, 3), 255, np.uint8)
    x0, y0 = MARGIN_LEFT, MARGIN_TOP
    top = max(int(c.max()), 1)
    panel = np.empty((h, w, 3), np.uint8)
    ci = np.minimum((np.arange(w) + 0.5) * nx // w, nx - 1).astype(int)
    cj = np.minimum((np.arange(h) + 0.5) * ny // h, ny - 1).astype(int)
    per_px = c[np.ix_(cj, ci)]
    panel[:] = _colours(per_px / top)
    panel[per_px == 0] = EMPTY_BGR
    img[y0:y0 + h, x0:x0 + w] = panel
    for k in range(1, nx):
        x = x0 + round(k * w / nx)
        cv2.line(img, (x, y0), (x, y0 + h - 1), (255, 255, 255), 1)
    for k in range(1, ny):
        y = y0 + round(k * h / ny)
        cv2.line(img, (x0, y), (x0 + w - 1, y), (255, 255, 255), 1)
    for j in range(ny):
        for i in range(nx):
            t = c[j, i] / top
            ink = (0, 0, 0) if t > 0.6 else (255, 255, 255)
            _text(img, str(int(c[j, i])), (x0 + round((i + 0.5) * w / nx), y0 + round((j + 0.5) * h / ny)),
                  0.42, 1, ink, align="centre")
    mask = np.zeros((h, w), np.uint8)
    for fp in footprints:
        fp = np.asarray(fp, float).reshape(-1, 2)
        if len(fp) >= 3:
            q = np.round(((fp + 0.5) * [w / width_px, h / height_px] - 0.5) * 16).astype(np.int32)
            cv2.fillPoly(mask, [q.reshape(-1, 1, 2)], 255, cv2.LINE_8, 4)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    shifted = [cnt + [x0, y0] for cnt in contours]
    cv2.polylines(img, shifted, True, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.polylines(img, shifted, True, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.rectangle(img, (x0 - 1, y0 - 1), (x0 + w, y0 + h), (90, 90, 90), 1)
    for u in _linear_ticks(width_px):
        x = int(round(x0 - 0.5 + (u + 0.5) * w / width_px))
        cv2.line(img, (x, y0 + h), (x, y0 + h + 5), (90, 90, 90), 1)
        _text(img, f"{u:g}", (x, y0 + h + 17), 0.45, align="centre")
    for v in _linear_ticks(height_px):
        y = int(round(y0 - 0.5 + (v + 0.5) * h / height_px))
        cv2.line(img, (x0 - 6, y), (x0 - 1, y), (90, 90, 90), 1)
        _text(img, f"{v:g}", (x0 - 9, y), 0.45, align="right")
    _text(img, "u (px), right", (x0 + w // 2, y0 + h + 40), 0.5, align="centre")
    _vertical_text(img, "v (px), down", (x0 - 64, y0 + h // 2), 0.5)
    bx = x0 + w + BAR_GAP
    img[y0:y0 + h, bx:bx + BAR_WIDTH] = _colours(np.linspace(1.0, 0.0, h))[:, None, :].repeat(BAR_WIDTH, axis=1)
    cv2.rectangle(img, (bx - 1, y0 - 1), (bx + BAR_WIDTH, y0 + h), (90, 90, 90), 1)
    for t in sorted({0, top // 2, top}):
        y = int(round(y0 + (h - 1) * (1 - t / top)))
        cv2.line(img, (bx + BAR_WIDTH, y), (bx + BAR_WIDTH + 5, y), (90, 90, 90), 1)
        _text(img, str(t), (bx + BAR_WIDTH + 9, y), 0.45)
    _vertical_text(img, "observations per cell", (bx + BAR_WIDTH + 60, y0 + h // 2), 0.45)
    sm = summary(c)
    _text(img, title or "coverage of the frame", (MARGIN_LEFT, 18), 0.7, 2)
    _text(img, f"{nx} x {ny} cells over the {width_px} x {height_px} px frame: {100 * sm['share']:.0f} % observed, "
               f"min {sm['min_per_cell']}, median {sm['median_per_cell']:g} per cell", (MARGIN_LEFT, 46), 0.5)
    _text(img, "red: no observation; line: the union of the targets' images (a convex hull per view and board)",
          (MARGIN_LEFT, fh - 14), 0.46)
    return img


def groups(scene):
    """The target ids whose image is one piece: each ChArUco board's corners, or the whole
    field (None) for other targets (``footprints``)."""
    if scene is None or scene.target_kind != "charuco" or len(scene.boards) < 2:
        return None
    from ..boards import corner_count

    return [set(range(b["first_corner_id"], b["first_corner_id"] + corner_count(b))) for b in scene.boards]


def footprints(truths, id_groups=None):
    """The targets' images: per view the convex hull (k, 2) px of its observations, one
    per group of ``id_groups`` (each board of a ChArUco field: ``groups``), else one."""
    from ..detect.occlusion import hull

    return [hull(observations(t, ids)) for t in truths for ids in (id_groups or [None])]


def write_figure(truths, cells, path, title="", id_groups=None):
    """coverage.png of the views' truth ``truths`` (``id_groups``: ``footprints``);
    SetupError when it cannot be written."""
    import cv2

    W, H = frame_size(truths)
    img = draw(counts(truths, cells), footprints(truths, id_groups), W, H, title)

    def write(tmp):
        if not cv2.imwrite(str(tmp), img):
            raise SetupError(f"OpenCV cannot write the PNG {tmp}")
    return write_with(path, write)
