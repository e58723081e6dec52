"""projection.png (figures.py, pure) from hand-made projection maps with known arrays."""

import cv2
import numpy as np
import pytest

from dltlab import figures
from dltlab.check.projection import ProjectionMap, grid_size, inside_convex
from dltlab.detect.occlusion import hull
from dltlab.errors import SetupError

W, H = 640, 480


def _map(error, sigma, targets=None, at_targets=(0.01, 0.01)):
    """A ProjectionMap on the grid the check uses, from callables of (u, v) grids; the
    targets' own (error, sigma) are ``at_targets``."""
    nx, ny = grid_size(W, H)
    u, v = np.linspace(0, W - 1, nx), np.linspace(0, H - 1, ny)
    uu, vv = np.meshgrid(u, v)
    t = np.array([[280.0, 200], [360, 200], [360, 280], [280, 280], [320, 240]]) if targets is None else targets
    outline = hull(t)
    inside = inside_convex(outline, np.column_stack([uu.ravel(), vv.ravel()])).reshape(ny, nx)
    return ProjectionMap(W, H, 50.0, u, v, error(uu, vv), sigma(uu, vv), inside, t, np.full(len(t), at_targets[0]),
                         np.full(len(t), at_targets[1]), outline)


def _at(img, box, u, v, dx=0.0):
    """The figure's BGR colour where panel ``box`` draws frame pixel (u, v), ``dx`` figure
    pixels to the right."""
    x0, y0, w, h = box
    return img[int(round(y0 + (v + 0.5) * h / H - 0.5)), int(round(x0 + (u + 0.5) * w / W - 0.5 + dx))].astype(int)


# error 10 px in the top-left quadrant, equal to sigma (0.01 px) elsewhere
def _quadrant(uu, vv):
    return np.where((uu < W / 2) & (vv < H / 2), 10.0, 0.01)


def _flat(uu, vv):
    return np.full(uu.shape, 0.01)


def test_the_png_is_written_decodes_and_keeps_the_frames_aspect(tmp_path):
    pm = _map(_quadrant, _flat)
    path = figures.projection_figure(pm, tmp_path / "projection.png", title="synthetic")
    img = cv2.imread(str(path))
    assert img is not None, "the PNG does not decode"
    assert (img.shape[1], img.shape[0]) == figures.figure_size(W, H)
    for x0, y0, w, h in figures.panel_boxes(W, H):
        assert max(w, h) == figures.PANEL_BOX_PX and abs(w / h - W / H) < 1 / h
        assert x0 + w <= img.shape[1] and y0 + h <= img.shape[0]
    # a portrait frame keeps its aspect too
    (_, _, w, h), _ = figures.panel_boxes(480, 960)
    assert (w, h) == (300, 600)
    assert not list(tmp_path.glob(".*")), "the temporary was left behind"


def test_one_colour_scale_the_panels_differ_only_where_the_arrays_do(tmp_path):
    pm = _map(_quadrant, _flat)
    img = figures.draw_projection(pm)
    err_box, sig_box = figures.panel_boxes(W, H)
    # bottom right: the same value in both arrays, so the same colour on the one scale
    same_e, same_s = _at(img, err_box, 3 * W / 4, 3 * H / 4), _at(img, sig_box, 3 * W / 4, 3 * H / 4)
    assert np.abs(same_e - same_s).max() <= 1
    # top left: 10 px against 0.01 px
    diff_e, diff_s = _at(img, err_box, W / 5, H / 5), _at(img, sig_box, W / 5, H / 5)
    assert np.abs(diff_e - diff_s).max() > 100
    assert np.abs(diff_s - same_s).max() <= 1          # sigma is flat: its corner is its centre
    # the colour bar runs from the smallest value (bottom) to the largest (top)
    x0, y0, w, h = sig_box
    bx = x0 + w + figures.BAR_GAP + figures.BAR_WIDTH // 2
    top, bottom = img[y0 + 1, bx].astype(int), img[y0 + h - 2, bx].astype(int)
    assert np.abs(top - diff_e).max() <= 3 and np.abs(bottom - same_e).max() <= 3


def test_the_log_scale_separates_values_a_linear_one_would_merge():
    """0.001 and 0.01 px (inside a hull) against 10 px (a corner): on a linear scale the
    first two would be the same colour; here they are far apart."""
    pm = _map(lambda uu, vv: np.where(uu < W / 2, 1e-3, 1e-2) + np.where((uu > W - 50) & (vv > H - 50), 10.0, 0),
              _flat)
    img = figures.draw_projection(pm)
    box = figures.panel_boxes(W, H)[0]
    assert np.abs(_at(img, box, W / 4, H / 4) - _at(img, box, 3 * W / 4, H / 4)).max() > 40


def test_an_infinite_error_is_drawn_apart_and_named_in_the_legend():
    def err(uu, vv):
        e = np.full(uu.shape, 0.01)
        e[:4, :4] = np.inf
        return e
    pm = _map(err, _flat)
    img = figures.draw_projection(pm)
    box = figures.panel_boxes(W, H)[0]
    assert tuple(_at(img, box, 5, 5)) == figures.OVER_BGR
    assert tuple(_at(img, box, W / 2 + 100, H - 20)) != figures.OVER_BGR
    assert figures.log_range(pm.true_error_px)[1] == 0.01   # the infinity does not stretch the scale


def test_targets_are_dots_filled_with_their_own_value_and_the_hull_a_line():
    pm = _map(_flat, _flat, at_targets=(1e-3, 10.0))
    img = figures.draw_projection(pm)
    err_box, sig_box = figures.panel_boxes(W, H)
    for box in (err_box, sig_box):
        ring = _at(img, box, 320, 240, dx=figures.TARGET_RADIUS_PX)   # white, round the fill
        hull_edge = _at(img, box, 320, 200)          # on the hull's top edge, between two targets
        background = _at(img, box, 100, 400)
        assert ring.min() > 200 and np.abs(hull_edge - background).max() > 50
    # the fill is the target's own value: the bottom of the scale in one, the top in the other
    assert np.abs(_at(img, err_box, 320, 240) - _at(img, sig_box, 320, 240)).max() > 100


def test_log_range_on_nice_values_and_at_most_the_allowed_decades():
    assert figures.log_range(np.array([0.0012, 0.026])) == (0.001, 0.05)
    lo, hi = figures.log_range(np.array([1e-12, 30.0]))
    assert hi == 50 and lo == pytest.approx(50 / 10 ** figures.MAX_DECADES)
    assert figures.log_range(np.zeros(3), np.array([np.nan])) == (1e-3, 1.0)
    assert figures.log_ticks(0.001, 0.5) == pytest.approx([0.001, 0.01, 0.1])
    assert figures.log_ticks(0.001, 0.05) == pytest.approx([0.001, 0.002, 0.005, 0.01, 0.02, 0.05])
    assert figures.log_ticks(0.01, 0.05) == pytest.approx([0.01, 0.02, 0.05])


def test_a_png_that_cannot_be_written_is_a_setup_error(tmp_path):
    with pytest.raises(SetupError, match="cannot write the PNG"):
        figures.projection_figure(_map(_flat, _flat), tmp_path / "missing-folder" / "projection.png")
