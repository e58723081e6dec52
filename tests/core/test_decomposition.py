import cv2
import numpy as np
import pytest
from conftest import random_camera

from dltlab.core import Eop, Iop, decompose, dlt_from_orientation
from dltlab.core.decomposition import METHODS, SIGN_RULES
from dltlab.core.dlt import dlt_matrix
from dltlab.core.errors import InputError, ReflectionError


def test_cross_check_with_cv2_decomposeProjectionMatrix(rng):
    for _ in range(100):
        iop, eop, X = random_camera(rng)
        L = dlt_from_orientation(iop, eop)
        K_cv, R_cv, C_h = cv2.decomposeProjectionMatrix(dlt_matrix(L))[:3]
        K_cv = K_cv / K_cv[2, 2]
        C = (C_h[:3] / C_h[3]).ravel()
        for m in METHODS:
            d = decompose(L, m, XYZ=X)
            # cv2 returns a K with positive diagonal whenever it can; ours has the slides'
            # signs. K F and F R^T with F = diag(s) are the same factorisation.
            F = np.diag(np.sign(np.diag(K_cv)) * np.sign(np.diag(d.K)))
            np.testing.assert_allclose(d.K @ F, K_cv, rtol=1e-9, atol=1e-9 * iop.cx)
            np.testing.assert_allclose(F @ d.R.T, R_cv, atol=1e-9)
            np.testing.assert_allclose(d.X0, C, rtol=1e-9, atol=1e-7)


def test_origin_rule_fails_loudly_when_origin_is_behind_the_camera(rng):
    # camera at Z = 100 looking down, ground origin 1000 above it: behind the camera
    iop, eop = Iop.simple(0.5, -0.3, 50.0), Eop(10, 20, -900, 0.05, -0.02, 0.3)
    X = np.array([[10, 20, -1000], [60, 20, -1010], [10, 70, -990], [-40, -30, -1005],
                  [35, -20, -1020], [-20, 45, -980]], float)
    L = dlt_from_orientation(iop, eop)
    for m in METHODS:
        with pytest.raises(ReflectionError, match="origin"):
            decompose(L, m, sign_rule="origin")
        for rule in ("depth", "det"):
            d = decompose(L, m, sign_rule=rule, XYZ=X)
            np.testing.assert_allclose(d.R, eop.R_image_to_ground, atol=1e-10)
            assert d.lam > 0  # positive here: the slides' "lambda is negative" needs the origin in view


def test_origin_rule_agrees_with_slides_when_origin_is_visible(rng):
    iop, eop, X = random_camera(rng)
    eop = Eop(0, 0, 500, 0.01, 0.02, 0.03)  # looking down at the origin
    L = dlt_from_orientation(iop, eop)
    assert all(decompose(L, "closed_form", sign_rule=r, XYZ=np.array([[0.0, 0, 0]])).lam < 0 for r in SIGN_RULES)


def test_mirrored_camera_is_a_reflection_error():
    iop, eop = Iop.simple(0, 0, 100), Eop(0, 0, 1000, 0.1, 0.1, 0.1)
    P = dlt_matrix(dlt_from_orientation(iop, eop))
    P_mirror = P @ np.diag([1.0, 1.0, -1.0, 1.0])  # a left-handed ground frame (Z -> -Z)
    L_mirror = (P_mirror / P_mirror[2, 3]).reshape(-1)[:11]
    X = np.array([[0, 0, 0], [100, 0, 10], [0, 100, -10], [50, 50, 5], [-80, 30, 0], [20, -60, 3]], float)
    for m in METHODS:
        with pytest.raises(ReflectionError):
            decompose(L_mirror, m, sign_rule="depth", XYZ=X * [1, 1, -1])


def test_points_on_both_sides_are_refused(rng):
    iop, eop = Iop.simple(0, 0, 100), Eop(0, 0, 100, 0, 0, 0)
    X = np.array([[0, 0, 0], [0, 0, 200.0]])
    with pytest.raises(InputError, match="both sides"):
        decompose(dlt_from_orientation(iop, eop), XYZ=X)


def test_not_a_camera_is_refused():
    with pytest.raises(InputError, match="singular"):
        decompose(np.zeros(11))
    with pytest.raises(InputError, match="11 parameters"):
        decompose(np.ones(10))
