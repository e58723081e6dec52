"""Markers OpenCV's first pass misses in a crowd are found by the second pass on crops."""

import cv2
import numpy as np
import pytest
from detect_synthetic import marker_image

from dltlab.detect import aruco

CELLS = 6


def _layout(rng, first):
    """The small layout where id 21 went missing: 640 x 480, 4 x 3 markers of 66 / 73 / 82 px
    (by a checker of levels) at (100 + 140 c, 90 + 140 r) +- 5 px, nearly square-on."""
    sizes = (66.0, 73.3, 82.5)
    markers = []
    for r in range(3):
        for c in range(4):
            centre = np.array([100 + 140 * c, 90 + 140 * r]) + rng.uniform(-5, 5, 2)
            a = np.radians(rng.uniform(-2, 2))
            R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            sq = np.array([[0, 0], [CELLS, 0], [CELLS, CELLS], [0, CELLS]], float)
            img_pts = (sq - CELLS / 2) / CELLS * sizes[(r + c) % 3] @ R.T + centre
            H = cv2.getPerspectiveTransform(sq.astype(np.float32), img_pts.astype(np.float32)).astype(np.float64)
            markers.append((first + 4 * r + c, H))
    img, centres, _ = marker_image((480, 640), markers, blur=0.5)
    return img, [m for m, _ in markers], centres


@pytest.mark.parametrize("first", [10, pytest.param(30, marks=pytest.mark.xfail(
    strict=True, reason="id 35 in one frame: even in a crop around it alone, OpenCV 4.11 decodes a "
                        "white-cell contour inside it as id 190 and drops the marker's own square"))])
def test_every_marker_of_the_small_layout_is_found(first):
    rng = np.random.default_rng(first)
    for _ in range(6):
        img, ids, centres = _layout(rng, first)
        det = aruco.detect_aruco(img, "DICT_4X4_250", ids)
        assert det.ids == ids, det.missing
        # 11-14 px per cell: above the ECC template's 8 px per cell, which limits the centre to
        # a few hundredths (tests/detect/test_aruco_synthetic.py); a wrong marker is pixels off
        assert np.abs(det.uv - centres).max() < 0.1


def test_without_the_second_pass_opencv_misses_some(monkeypatch):
    """The same frames with the second pass off: OpenCV's first pass alone loses markers
    (so the test above is not passing by luck of the layout)."""
    monkeypatch.setattr(aruco, "_second_pass", lambda *a, **k: [])
    missed = 0
    for first in (10, 30):
        rng = np.random.default_rng(first)
        for _ in range(6):
            img, ids, _ = _layout(rng, first)
            missed += len(aruco.detect_aruco(img, "DICT_4X4_250", ids).missing)
    assert missed > 0


@pytest.mark.parametrize("first", [10, 30])
def test_with_a_prediction_every_marker_of_the_small_layout_is_found(first):
    """With the camera's prediction (to 3 px) the second pass looks in upscaled crops around
    the missing markers with perimeter limits around the predicted one, so the white-cell
    contour that reads as id 190 inside id 35 is no candidate there: every marker is found,
    in the frames where the test above fails too."""
    from detect_synthetic import KnownCamera
    rng = np.random.default_rng(first)
    for _ in range(6):
        img, ids, centres = _layout(rng, first)
        guess = centres + rng.uniform(-2, 2, centres.shape)
        det = aruco.detect_aruco(img, "DICT_4X4_250", ids, KnownCamera(guess, 3.0, 33.0))
        assert det.ids == ids, det.missing
        assert np.abs(det.uv - centres).max() < 0.1
