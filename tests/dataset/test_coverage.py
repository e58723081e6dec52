"""A dataset's coverage of the frame (pure): cells, the summary, and coverage.png."""

import cv2
import numpy as np

from dltlab.dataset import coverage
from dltlab.dataset.calibration_poses import cell_counts


def truth(uv, visible, W=80, H=60):
    return {"opencv": {"width": W, "height": H},
            "targets": [{"id": k, "u": None if p is None else p[0], "v": None if p is None else p[1], "visible": s}
                        for k, (p, s) in enumerate(zip(uv, visible))]}


def test_cells_split_the_frame_at_pixel_edges():
    W, H = 80, 60
    # the frame spans -0.5 .. W - 0.5; a cell of 10 px ends at 9.5
    uv = np.array([[-0.5, -0.5], [9.49, 0], [9.5, 0], [W - 0.5, H - 0.5], [39.5, 29.49]])
    c = cell_counts([uv], W, H, (8, 6))
    assert c.shape == (6, 8) and c.sum() == 5
    assert c[0, 0] == 2 and c[0, 1] == 1 and c[5, 7] == 1 and c[2, 4] == 1


def test_summary_counts_only_visible_targets_over_all_views():
    a = truth([(5, 5), (75, 55), (40, 30), None], [True, True, False, False])
    b = truth([(5, 5), (6, 6)], [True, True])
    c = coverage.counts([a, b], (4, 3))
    assert c[0, 0] == 3 and c[2, 3] == 1 and c.sum() == 4
    s = coverage.summary(c)
    assert s == {"cells": [4, 3], "share": 2 / 12, "min_per_cell": 0, "median_per_cell": 0.0}
    full = np.arange(1, 13).reshape(3, 4)
    assert coverage.summary(full) == {"cells": [4, 3], "share": 1.0, "min_per_cell": 1, "median_per_cell": 6.5}


def test_figure_marks_empty_cells_and_outlines_the_union_of_the_views(tmp_path, rng):
    W, H = 400, 300
    views = []
    for _ in range(3):    # three boards' images in the left half; the right half empty
        x0, y0 = rng.uniform(0, 120), rng.uniform(0, 200)
        g = np.stack(np.meshgrid(np.linspace(x0, x0 + 70, 5), np.linspace(y0, y0 + 90, 4)), -1).reshape(-1, 2)
        views.append(truth([tuple(p) for p in g], [True] * len(g), W, H))
    path = coverage.write_figure(views, (8, 6), tmp_path / "coverage.png", "test")
    img = cv2.imread(str(path))
    assert img is not None and img.shape[0] > 300 and img.shape[1] > 400
    c = coverage.counts(views, (8, 6))
    assert (c[:, 4:] == 0).all() and c.sum() == 60
    s = coverage.PANEL_BOX_PX / max(W, H)
    # the centre of an empty cell (right half) is the empty colour, the centre of the busiest is not
    j, i = 0, 7
    y, x = coverage.MARGIN_TOP + int((j + 0.5) * H * s / 6) + 12, coverage.MARGIN_LEFT + int((i + 0.5) * W * s / 8)
    assert tuple(img[y, x]) == coverage.EMPTY_BGR
    j, i = np.unravel_index(np.argmax(c), c.shape)
    y, x = coverage.MARGIN_TOP + int((j + 0.5) * H * s / 6) + 12, coverage.MARGIN_LEFT + int((i + 0.5) * W * s / 8)
    assert tuple(img[y, x]) != coverage.EMPTY_BGR
    # the outline: drawing the footprints changes pixels of the panel's left half only
    bare = coverage.draw(c, [], W, H, "test")
    changed = (bare != img).any(axis=2)[coverage.MARGIN_TOP:coverage.MARGIN_TOP + round(H * s),
                                        coverage.MARGIN_LEFT:coverage.MARGIN_LEFT + round(W * s)]
    assert changed[:, : round(W * s * 0.45)].sum() > 200 and changed[:, round(W * s * 0.5):].sum() == 0
    assert not (bare != img).any(axis=2)[: coverage.MARGIN_TOP].any()


def test_a_field_of_boards_is_outlined_board_by_board():
    from pathlib import Path

    from dltlab import scene_file
    from dltlab.core.frames import project_to_pixels

    sc = scene_file.load(Path(__file__).resolve().parents[2] / "scenes" / "charuco-pair.json")
    g = coverage.groups(sc)
    assert [len(ids) for ids in g] == [35, 35] and not g[0] & g[1]
    proj = project_to_pixels(sc.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.dist)
    t = truth([tuple(p) for p in proj.uv], list(proj.visible), sc.width_px, sc.height_px)
    for k, target in enumerate(t["targets"]):
        target["id"] = sc.ids[k]
    one, per_board = coverage.footprints([t]), coverage.footprints([t], g)
    assert len(one) == 1 and len(per_board) == 2
    from dltlab.detect.occlusion import area
    # the boards' hulls leave out the gap between the boards that the field's hull spans
    assert area(per_board[0]) + area(per_board[1]) < area(one[0])
    assert coverage.groups(scene_file.load(Path(__file__).resolve().parents[2] / "scenes" / "seed-exp1.json")) is None
