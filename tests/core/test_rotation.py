import numpy as np
import pytest

from dltlab.core import opk_from_rotation, rotation_from_opk
from dltlab.core.errors import InputError
from dltlab.core.rotation import wrap_angle


def _elementary(w, p, k):
    Rw = np.array([[1, 0, 0], [0, np.cos(w), -np.sin(w)], [0, np.sin(w), np.cos(w)]])
    Rp = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rk = np.array([[np.cos(k), -np.sin(k), 0], [np.sin(k), np.cos(k), 0], [0, 0, 1]])
    return Rw @ Rp @ Rk


def test_matches_the_slides_product_of_elementary_rotations(rng):
    for w, p, k in rng.uniform(-3, 3, (50, 3)):
        np.testing.assert_allclose(rotation_from_opk(w, p, k), _elementary(w, p, k), atol=1e-15)


def test_round_trip_random_angles(rng):
    w = rng.uniform(-np.pi, np.pi, 2000)
    p = rng.uniform(-np.pi / 2 + 1e-6, np.pi / 2 - 1e-6, 2000)
    k = rng.uniform(-np.pi, np.pi, 2000)
    R = rotation_from_opk(w, p, k)
    assert R.shape == (2000, 3, 3)
    w2, p2, k2 = opk_from_rotation(R)
    assert np.abs(wrap_angle(w2 - w)).max() < 1e-9
    assert np.abs(p2 - p).max() < 1e-9
    assert np.abs(wrap_angle(k2 - k)).max() < 1e-9
    np.testing.assert_allclose(np.linalg.det(R), 1, atol=1e-12)


@pytest.mark.parametrize("phi", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2 + 1e-9,
                                 np.pi / 2 - 1e-13, np.nextafter(np.pi / 2, 0)])
def test_near_and_at_gimbal_lock_the_angles_reproduce_R_without_nan(phi, rng):
    for w, k in rng.uniform(-3, 3, (20, 2)):
        R = rotation_from_opk(w, phi, k)
        angles = opk_from_rotation(R)
        assert np.all(np.isfinite(angles))
        np.testing.assert_allclose(rotation_from_opk(*angles), R, atol=1e-9)


def test_gimbal_lock_convention_kappa_zero():
    R = rotation_from_opk(0.3, np.pi / 2, 0.2)
    w, p, k = opk_from_rotation(R)
    assert k == 0 and p == pytest.approx(np.pi / 2)
    assert w == pytest.approx(0.5)           # omega + kappa is what is defined
    R = rotation_from_opk(0.3, -np.pi / 2, 0.2)
    w, p, k = opk_from_rotation(R)
    assert k == 0 and w == pytest.approx(0.3 - 0.2)   # kappa - omega is what is defined


def test_rejects_non_rotations():
    with pytest.raises(InputError, match="proper rotation"):
        opk_from_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InputError, match="proper rotation"):
        opk_from_rotation(2 * np.eye(3))
    with pytest.raises(InputError, match="NaN"):
        opk_from_rotation(np.full((3, 3), np.nan))
    with pytest.raises(InputError, match="NaN"):
        rotation_from_opk(np.nan, 0, 0)
