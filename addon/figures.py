"""The check's figures: projection.png (pure; no Blender).

``projection_figure`` draws a ``check.projection.ProjectionMap``: the recovered camera's
true projection error and its predicted sigma over the frame, as two heat maps on one
logarithmic colour scale, with the used targets and their hull (the covered region) on
both, pixel axes as the project's pixels are (u right, v down) and a colour bar in px.
``dltlab check`` writes it beside its report; ``dltlab score`` draws the same figure.

Drawn with OpenCV, not matplotlib: the check also runs inside Blender (the add-on), whose
Python has OpenCV from the extension's wheels but no matplotlib
(tests/ui/test_extension_zip.py holds the extension to what Blender and its wheels
provide). OpenCV's Hershey fonts are ASCII only, so text is spelt out ("sigma").
"""

import math

import numpy as np

from .atomic import write_with
from .errors import SetupError

PANEL_BOX_PX = 600        # each panel fits in this square, the frame's aspect kept
MARGIN_LEFT, PANEL_GAP, MARGIN_TOP, MARGIN_BOTTOM = 84, 96, 88, 84
BAR_GAP, BAR_WIDTH, MARGIN_RIGHT = 30, 22, 90
# The scale spans at most this many decades below the largest value: an exact point
# (1e-12 px) would otherwise stretch the bar over a dozen decades that nothing else uses.
MAX_DECADES = 5
OVER_BGR = (255, 0, 255)  # a grid pixel the recovered camera cannot image (infinite error)
TEXT_BGR, FRAME_BGR = (30, 30, 30), (90, 90, 90)
TARGET_RADIUS_PX = 4


def panel_boxes(width_px, height_px):
    """[(x0, y0, w, h)] of the two panels in the figure (the error's, then sigma's)."""
    s = PANEL_BOX_PX / max(width_px, height_px)
    w, h = max(1, round(width_px * s)), max(1, round(height_px * s))
    return [(MARGIN_LEFT, MARGIN_TOP, w, h), (MARGIN_LEFT + w + PANEL_GAP, MARGIN_TOP, w, h)]


def figure_size(width_px, height_px):
    """(width, height) of the figure, px."""
    (_, _, w, h), (x1, _, _, _) = panel_boxes(width_px, height_px)
    return x1 + w + BAR_GAP + BAR_WIDTH + MARGIN_RIGHT, MARGIN_TOP + h + MARGIN_BOTTOM


def _nice(x, up):
    """The nearest 1, 2 or 5 x 10^k at or above (``up``) or below ``x`` > 0."""
    k = math.floor(math.log10(x))
    steps = [m * 10.0 ** e for e in (k - 1, k, k + 1) for m in (1, 2, 5)]
    return min(s for s in steps if s >= x * (1 - 1e-12)) if up else max(s for s in steps if s <= x * (1 + 1e-12))


def log_range(*arrays):
    """(lo, hi) px: one colour scale for every array, on nice 1-2-5 values, at most
    MAX_DECADES wide. A logarithmic scale, because the true error grows by orders of
    magnitude from inside the targets' hull (thousandths of a pixel) to the frame's corners
    beyond them (up to tens of pixels): on a linear one the whole covered region, where the
    camera was observed, would be one colour, and so would most of sigma's map."""
    vals = np.concatenate([np.asarray(a, float).ravel() for a in arrays])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if not len(vals):
        return 1e-3, 1.0
    hi = _nice(float(vals.max()), up=True)
    lo = max(_nice(float(vals.min()), up=False), _nice(hi / 10 ** MAX_DECADES, up=False))
    return (lo, hi) if lo < hi else (_nice(hi / 10, up=False), hi)


def log_ticks(lo, hi):
    """The colour bar's ticks: decades, or 1-2-5 steps where the scale spans less than two."""
    mults = (1,) if math.log10(hi / lo) >= 2 else (1, 2, 5)
    k0, k1 = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    ticks = [m * 10.0 ** k for k in range(k0, k1 + 1) for m in mults]
    return [t for t in ticks if lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9)]


def _tick_label(t):
    return f"{t:g}" if t >= 1e-3 else f"{t:.0e}"


def _linear_ticks(n_px):
    """Pixel-axis ticks every 1, 2 or 5 x 10^k px, about five over the axis."""
    step = _nice(max(n_px, 2) / 5, up=True)
    return [k * step for k in range(int((n_px - 1) // step) + 1)]


def _ascii(text):
    return "".join(c if ord(c) < 128 else "?" for c in str(text).replace("σ", "sigma").replace("×", "x"))


def _text(img, text, org, scale=0.5, thick=1, colour=TEXT_BGR, align="left"):
    import cv2

    text = _ascii(text)
    (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)
    x = {"left": org[0], "right": org[0] - tw, "centre": org[0] - tw // 2}[align]
    cv2.putText(img, text, (int(x), int(org[1] + th // 2)), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thick,
                cv2.LINE_AA)


def _vertical_text(img, text, centre, scale=0.5):
    """Text read bottom to top, centred on ``centre`` (x, y)."""
    import cv2

    text = _ascii(text)
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    patch = np.full((th + base + 4, tw + 4, 3), 255, np.uint8)
    cv2.putText(patch, text, (2, th + 2), cv2.FONT_HERSHEY_SIMPLEX, scale, TEXT_BGR, 1, cv2.LINE_AA)
    patch = cv2.rotate(patch, cv2.ROTATE_90_COUNTERCLOCKWISE)
    ph, pw = patch.shape[:2]
    x0, y0 = int(centre[0] - pw / 2), int(centre[1] - ph / 2)
    img[y0:y0 + ph, x0:x0 + pw] = np.minimum(img[y0:y0 + ph, x0:x0 + pw], patch)


def _colours(t):
    """BGR uint8 (..., 3) of scale positions ``t`` in [0, 1] (viridis: readable in grey too)."""
    import cv2

    idx = np.clip(np.round(np.asarray(t) * 255), 0, 255).astype(np.uint8)
    if idx.size == 0:       # no targets to fill (dltlab score's map has none): cv2 returns None for none
        return np.zeros((*idx.shape, 3), np.uint8)
    return cv2.applyColorMap(idx.reshape(-1, 1), cv2.COLORMAP_VIRIDIS).reshape(*idx.shape, 3)


def _scale_pos(values, lo, hi):
    v = np.asarray(values, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (np.log10(np.clip(v, lo, hi)) - math.log10(lo)) / (math.log10(hi) - math.log10(lo))
    return np.where(np.isfinite(v), t, 1.0)


def _heat(pm, grid, box, lo, hi):
    """The panel's pixels (h, w, 3): the grid's scale positions interpolated linearly (in
    log) between its points, which sit at the frame's first and last pixel centres."""
    import cv2

    _, _, w, h = box
    W, H = pm.width_px, pm.height_px
    u = (np.arange(w) + 0.5) * W / w - 0.5
    v = (np.arange(h) + 0.5) * H / h - 0.5
    fx = np.interp(u, pm.u_px, np.arange(len(pm.u_px))).astype(np.float32)
    fy = np.interp(v, pm.v_px, np.arange(len(pm.v_px))).astype(np.float32)
    mx, my = np.meshgrid(fx, fy)
    t = cv2.remap(_scale_pos(grid, lo, hi).astype(np.float32), mx, my, cv2.INTER_LINEAR,
                  borderMode=cv2.BORDER_REPLICATE)
    over = cv2.remap((~np.isfinite(grid)).astype(np.uint8), mx, my, cv2.INTER_NEAREST,
                     borderMode=cv2.BORDER_REPLICATE).astype(bool)
    rgb = _colours(t)
    rgb[over] = OVER_BGR
    return rgb


def draw_projection(pm, title="", panels=None, subtitle=None, legend=None):
    """The figure (BGR uint8) of ``pm``; see the module docstring. ``panels``: the two
    panels' labels, ``subtitle`` and ``legend``: the lines under the title and at the foot,
    for a map whose two grids are not (true error, predicted sigma): ``dltlab score``
    draws a calibration's error without and with its aligning rotation."""
    import cv2

    W, H = pm.width_px, pm.height_px
    fw, fh = figure_size(W, H)
    img = np.full((fh, fw, 3), 255, np.uint8)
    lo, hi = log_range(pm.true_error_px, pm.predicted_sigma_px, pm.target_error_px, pm.target_sigma_px)
    boxes = panel_boxes(W, H)
    labels = panels or ("true error: recovered minus true projection", "predicted sigma of the projection")
    panels = [(labels[0], pm.true_error_px, pm.target_error_px),
              (labels[1], pm.predicted_sigma_px, pm.target_sigma_px)]
    _text(img, title or "projection over the frame", (MARGIN_LEFT, 18), 0.7, 2)
    _text(img, subtitle or (f"grid {len(pm.u_px)} x {len(pm.v_px)} over the {W} x {H} px frame, at depth "
                            f"{pm.depth:.4g} along the true optical axis; one logarithmic colour scale for both"),
          (MARGIN_LEFT, 44), 0.5)
    for (label, grid, at_targets), box in zip(panels, boxes):
        x0, y0, w, h = box
        img[y0:y0 + h, x0:x0 + w] = _heat(pm, grid, box, lo, hi)

        def to_fig(uv, x0=x0, y0=y0, w=w, h=h):
            # frame pixel edges u = -0.5 and W - 0.5 onto the panel's outer pixel edges; OpenCV
            # draws in pixel-centre coordinates, so the panel's left edge is x0 - 0.5
            uv = np.asarray(uv, float).reshape(-1, 2)
            return np.column_stack([x0 - 0.5 + (uv[:, 0] + 0.5) * w / W, y0 - 0.5 + (uv[:, 1] + 0.5) * h / H])

        shift = 4   # OpenCV's sub-pixel drawing: coordinates in 1/16 px
        if len(pm.hull_px) >= 3:
            poly = np.round(to_fig(pm.hull_px) * 2 ** shift).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [poly], True, (0, 0, 0), 3, cv2.LINE_AA, shift)
            cv2.polylines(img, [poly], True, (255, 255, 255), 1, cv2.LINE_AA, shift)
        fill = _colours(_scale_pos(at_targets, lo, hi)).reshape(-1, 3)
        fill[~np.isfinite(np.asarray(at_targets, float)).ravel()] = OVER_BGR
        for p, c in zip(to_fig(pm.targets_px), fill):
            if not np.isfinite(p).all():
                continue
            q = tuple(int(round(a * 2 ** shift)) for a in p)
            # a black rim, a white ring, the fill: the dot stands out on any colour of the scale
            for r, colour in ((TARGET_RADIUS_PX + 1.5, (0, 0, 0)), (TARGET_RADIUS_PX + 0.5, (255, 255, 255)),
                              (TARGET_RADIUS_PX - 1.0, tuple(int(k) for k in c))):
                cv2.circle(img, q, int(round(r * 2 ** shift)), colour, -1, cv2.LINE_AA, shift)
        cv2.rectangle(img, (x0 - 1, y0 - 1), (x0 + w, y0 + h), FRAME_BGR, 1)
        _text(img, label + " (px)", (x0 + w // 2, y0 - 14), 0.55, 1, align="centre")
        for u in _linear_ticks(W):
            x = int(round(to_fig([[u, 0]])[0, 0]))
            cv2.line(img, (x, y0 + h), (x, y0 + h + 5), FRAME_BGR, 1)
            _text(img, f"{u:g}", (x, y0 + h + 17), 0.45, align="centre")
        for v in _linear_ticks(H):
            y = int(round(to_fig([[0, v]])[0, 1]))
            cv2.line(img, (x0 - 6, y), (x0 - 1, y), FRAME_BGR, 1)
            _text(img, f"{v:g}", (x0 - 9, y), 0.45, align="right")
        _text(img, "u (px), right", (x0 + w // 2, y0 + h + 40), 0.5, align="centre")
        _vertical_text(img, "v (px), down", (x0 - 64, y0 + h // 2), 0.5)
    # the colour bar, bottom lo to top hi
    x0, y0, w, h = boxes[1]
    bx = x0 + w + BAR_GAP
    bar = _colours(np.linspace(1.0, 0.0, h))[:, None, :].repeat(BAR_WIDTH, axis=1)
    img[y0:y0 + h, bx:bx + BAR_WIDTH] = bar
    cv2.rectangle(img, (bx - 1, y0 - 1), (bx + BAR_WIDTH, y0 + h), FRAME_BGR, 1)
    span = math.log10(hi) - math.log10(lo)
    for t in log_ticks(lo, hi):
        y = int(round(y0 + (h - 1) * (1 - (math.log10(t) - math.log10(lo)) / span)))
        cv2.line(img, (bx + BAR_WIDTH, y), (bx + BAR_WIDTH + 5, y), FRAME_BGR, 1)
        _text(img, _tick_label(t), (bx + BAR_WIDTH + 9, y), 0.45)
    _text(img, "px", (bx + BAR_WIDTH // 2, y0 - 14), 0.55, align="centre")
    _vertical_text(img, "log scale", (bx + BAR_WIDTH + 74, y0 + h // 2), 0.45)
    legend = legend or (f"dots: the {len(pm.targets_px)} used targets at their true images, filled with their own "
                        "value; line: their convex hull, the covered region")
    if not (np.isfinite(pm.true_error_px).all() and np.isfinite(pm.predicted_sigma_px).all()):
        legend += "; magenta: no projection (beyond the recovered lens's fold)"
    _text(img, legend, (MARGIN_LEFT, fh - 14), 0.48)
    return img


def projection_figure(pm, path, title="", **labels):
    """Draw ``pm`` (``draw_projection``) and write it to ``path`` (PNG); SetupError when it
    cannot be written. Returns the path."""
    import cv2

    img = draw_projection(pm, title, **labels)

    def write(tmp):
        if not cv2.imwrite(str(tmp), img):
            raise SetupError(f"OpenCV cannot write the PNG {tmp}")
    return write_with(path, write)
