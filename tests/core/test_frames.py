"""Pixel grids, OpenCV's frame, the one visibility rule, and frames from a normal."""

import numpy as np
import pytest

from dltlab.core import Eop, Iop, frame_from_z, in_frame, project, project_to_pixels
from dltlab.core.errors import InputError
from dltlab.core.frames import comparator_to_pixel, opencv_camera, pixel_calibration_matrix, pixel_to_comparator


def test_in_frame_edges_and_nan():
    uv = np.array([[-0.5, -0.5], [99.5, 49.5], [-0.5001, 10], [10, 49.5001], [np.nan, 3.0], [50, 20]])
    np.testing.assert_array_equal(in_frame(uv, 100, 50), [True, True, False, False, False, True])


def test_project_to_pixels_flags_behind_and_outside(rng):
    iop, eop = Iop(0.1, -0.1, 20.0, 20.5), Eop(0.0, 0.0, 10.0, 0.0, 0.0, 0.0)
    W, H, p = 640, 480, 0.02
    X = np.column_stack([rng.uniform(-20, 20, 200), rng.uniform(-20, 20, 200), rng.uniform(-5, 15, 200)])
    pp = project_to_pixels(X, iop, eop, W, H, p)
    proj = project(X, iop, eop)
    np.testing.assert_array_equal(pp.in_front, X[:, 2] < 10.0)
    assert np.all(np.isnan(pp.uv[~pp.in_front]))
    uv = comparator_to_pixel(proj.xy[pp.in_front], W, H, p)
    np.testing.assert_array_equal(pp.uv[pp.in_front], uv)
    inside = (uv[:, 0] >= -0.5) & (uv[:, 0] <= W - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] <= H - 0.5)
    np.testing.assert_array_equal(pp.visible[pp.in_front], inside)
    assert not pp.visible[~pp.in_front].any() and 0 < pp.visible.sum() < pp.in_front.sum()
    none = project_to_pixels(X[X[:, 2] > 10.0], iop, eop, W, H, p)        # all behind: no error, no pixels
    assert not none.in_front.any() and np.isnan(none.uv).all()


def test_pixel_grid_round_trip_and_centre():
    uv = np.array([[0.0, 0.0], [639.0, 479.0], [319.5, 239.5]])
    xy = pixel_to_comparator(uv, 640, 480, 0.01)
    np.testing.assert_allclose(xy[2], [0.0, 0.0], atol=1e-15)               # the centre of the grid
    np.testing.assert_allclose(xy[0], [-3.195, 2.395])                     # y up, first centre at 0
    np.testing.assert_allclose(comparator_to_pixel(xy, 640, 480, 0.01), uv, atol=1e-12)
    with pytest.raises(InputError, match="pixel grid"):
        pixel_to_comparator(uv, 0, 480, 0.01)


def test_opencv_K_is_the_pixel_calibration_matrix_and_projects_like_core(rng):
    iop, eop = Iop(0.3, -0.2, 35.0, 35.4, 0.002), Eop(1.0, 2.0, 50.0, 0.1, -0.05, 0.4)
    K, R, t = opencv_camera(iop, eop, 1600, 1200, 0.02)
    np.testing.assert_array_equal(K, pixel_calibration_matrix(iop, 1600, 1200, 0.02))
    X = eop.centre + (np.column_stack([rng.uniform(-5, 5, 20), rng.uniform(-5, 5, 20), -rng.uniform(30, 60, 20)])
                      @ eop.R_image_to_ground.T)
    h = (X @ R.T + t) @ K.T
    np.testing.assert_allclose(h[:, :2] / h[:, 2:], project_to_pixels(X, iop, eop, 1600, 1200, 0.02).uv, atol=1e-9)


def test_frame_from_z(rng):
    for _ in range(100):
        z, up = rng.normal(size=3), rng.normal(size=3)
        F = frame_from_z(z, up)
        np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
        assert np.linalg.det(F) == pytest.approx(1.0)
        np.testing.assert_allclose(F[:, 2], z / np.linalg.norm(z), atol=1e-12)
        assert F[:, 1] @ up > 0 and abs(F[:, 0] @ up) < 1e-9 * np.linalg.norm(up)   # y is up's projection
    for z in ([0, 0, 1], [0, 1, 0]):                      # up parallel to z: the fallbacks
        F = frame_from_z(z, z)
        np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
    with pytest.raises(InputError, match="non-zero z axis"):
        frame_from_z([0, 0, 0], [0, 1, 0])
