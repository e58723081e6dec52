"""The target-field generator (pure): grids, checker levels, back-projection."""

import numpy as np
import pytest

from dltlab import fields
from dltlab.core import Eop, Iop
from dltlab.core.frames import project_to_pixels
from dltlab.errors import InputError


def test_grid_rows_then_columns_and_jitter_bounds(rng):
    uv = fields.grid_px(3, 2, (10.0, 20.0), (5.0, 7.0))
    np.testing.assert_array_equal(uv, [[10, 20], [15, 20], [20, 20], [10, 27], [15, 27], [20, 27]])
    j = fields.grid_px(3, 2, (10.0, 20.0), (5.0, 7.0), (1.0, 0.5), rng)
    assert np.all(np.abs(j - uv) <= [1.0, 0.5]) and np.any(j != uv)
    with pytest.raises(InputError, match="random generator"):
        fields.grid_px(3, 2, (0, 0), (1, 1), (1.0, 0.0))


def test_checker_alternates_levels():
    np.testing.assert_array_equal(fields.checker(2, 3, 2), [0, 1, 0, 1, 0, 1])
    np.testing.assert_array_equal(fields.checker(2, 3, 4, column_step=2), [0, 2, 0, 1, 3, 1])


@pytest.mark.parametrize("plane", fields.PLANES)
def test_back_projected_points_reproject_to_their_pixels_on_their_levels(plane, rng):
    iop = Iop(0.02, -0.01, 8.0, 8.05)
    eop = Eop.from_degrees(0.1, -0.2, 3.0, 5.0, -4.0, 20.0)
    uv = fields.grid_px(6, 4, (80, 60), (90, 80), (10, 10), rng)
    levels = np.array([0.0, 0.3, 0.6])[fields.checker(4, 6, 3)] + (2.0 if plane == "depth" else 0.0)
    X = fields.back_project(uv, levels, iop, eop, 640, 480, 0.01, plane=plane)
    np.testing.assert_allclose(project_to_pixels(X, iop, eop, 640, 480, 0.01).uv, uv, atol=1e-8)
    if plane == "Z":
        np.testing.assert_array_equal(X[:, 2], levels)
    else:
        np.testing.assert_allclose((X - eop.centre) @ -eop.R_image_to_ground[:, 2], levels, rtol=1e-12)


def test_a_level_behind_the_camera_is_refused():
    iop, eop = Iop(0, 0, 8.0, 8.0), Eop(0, 0, 3.0, 0, 0, 0)
    with pytest.raises(InputError, match="in front of the camera"):
        fields.back_project([[320, 240]], [5.0], iop, eop, 640, 480, 0.01)   # Z = 5 is above a nadir camera at 3
    with pytest.raises(InputError, match="plane must be"):
        fields.back_project([[320, 240]], [1.0], iop, eop, 640, 480, 0.01, plane="X")


def test_points_json_ids_and_rounding():
    pts = fields.points_json([[1.23456, 2.0, 3.0], [4.0, 5.0, 6.0]], first_id=7, decimals=2)
    assert pts == [{"id": 7, "X": 1.23, "Y": 2.0, "Z": 3.0}, {"id": 8, "X": 4.0, "Y": 5.0, "Z": 6.0}]
