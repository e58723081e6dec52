"""ChArUco corners on synthetic images of a board under known homographies (pure)."""

import numpy as np
import pytest

from dltlab import boards
from dltlab.detect.charuco import detect_charuco

DICT = "DICT_4X4_250"


def _render(board, H, shape, ss=4):
    """The board's raster (the one Blender textures with) seen through the homography H
    (board units -> px), anti-aliased by ss x ss supersampling, on black."""
    k = boards.RASTER_PX_PER_SQUARE
    raster, margin = boards.board_image(board, DICT, k)
    scale = k / board["square"]
    h, w = shape
    yy, xx = np.mgrid[0:h * ss, 0:w * ss]
    u, v = (xx + 0.5) / ss - 0.5, (yy + 0.5) / ss - 0.5          # first pixel's centre at 0
    p = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(H).T
    cx = np.floor((p[..., 0] / p[..., 2] + margin) * scale).astype(int)
    cy = np.floor((p[..., 1] / p[..., 2] + margin) * scale).astype(int)
    ok = (cx >= 0) & (cy >= 0) & (cx < raster.shape[1]) & (cy < raster.shape[0]) & (p[..., 2] > 0)
    val = np.zeros(u.shape)
    val[ok] = raster[cy[ok], cx[ok]]
    return val.reshape(h, ss, w, ss).mean(axis=(1, 3)).astype(np.float32)


def _homography(rng, board, shape):
    """A random view of the whole board: mild perspective, any rotation, 30-45 px squares."""
    s = board["square"]
    size = np.array([board["squares_x"], board["squares_y"]]) * s
    px = rng.uniform(30, 45) / s
    a = rng.uniform(-np.pi, np.pi)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) * px
    centre = np.array(shape[::-1]) / 2 + rng.uniform(-20, 20, 2)
    H = np.eye(3)
    H[:2, :2] = R
    H[:2, 2] = centre - R @ (size / 2)
    H[2, :2] = rng.uniform(-0.3, 0.3, 2) / (size.max())
    return H


def _project(H, q):
    h = np.column_stack([q, np.ones(len(q))]) @ H.T
    return h[:, :2] / h[:, 2:]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_refined_corners_are_the_true_corners_and_opencvs_are_half_a_pixel_off(seed):
    rng = np.random.default_rng(seed)
    b = boards.layout([{"squares_x": 7, "squares_y": 5, "square": 0.035, "marker": 0.026,
                        "pose": {"X": 0, "Y": 0, "Z": 0, "omega_deg": 0, "phi_deg": 0, "kappa_deg": 0}}])[0]
    shape = (480, 640)
    H = _homography(rng, b, shape)
    img = _render(b, H, shape)
    ids = list(range(boards.corner_count(b)))
    det = detect_charuco(img, [b], DICT, ids)
    true = dict(zip(ids, _project(H, boards.corners_board(b))))
    err = np.array([u - true[i] for i, u in zip(det.ids, det.uv)])
    assert len(det.ids) >= 0.9 * len(ids)
    # 4x4 supersampling is exact to about 0.01 px; measured max 0.02 px over these seeds
    assert np.abs(err).max() < 0.04, np.abs(err).max()
    raw = np.array([det.raw_uv[i] - true[i] for i in det.raw_uv])
    # OpenCV 4.11's CharucoDetector corners: about +0.5 px in both axes (another pixel-centre convention)
    assert 0.3 < raw[:, 0].mean() < 0.7 and 0.3 < raw[:, 1].mean() < 0.7


def test_a_board_partly_outside_the_frame_keeps_only_what_is_measurable():
    rng = np.random.default_rng(5)
    b = boards.layout([{"squares_x": 7, "squares_y": 5, "square": 0.035, "marker": 0.026,
                        "pose": {"X": 0, "Y": 0, "Z": 0, "omega_deg": 0, "phi_deg": 0, "kappa_deg": 0}}])[0]
    shape = (480, 640)
    H = _homography(rng, b, shape)
    H[0, 2] += 140 * H[2, 2]           # push the board partly off the right edge
    img = _render(b, H, shape)
    ids = list(range(boards.corner_count(b)))
    det = detect_charuco(img, [b], DICT, ids)
    true = dict(zip(ids, _project(H, boards.corners_board(b))))
    assert 0 < len(det.ids) < len(ids)
    for i, u in zip(det.ids, det.uv):
        assert np.linalg.norm(u - true[i]) < 0.05
        assert 0 <= u[0] <= 639
