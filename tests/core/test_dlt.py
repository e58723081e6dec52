import warnings

import numpy as np
import pytest
from conftest import assert_camera_close, random_camera

from dltlab.core import (
    Eop,
    Iop,
    decompose,
    dlt_from_orientation,
    dlt_project,
    estimate_dlt,
    estimate_dlt_batch,
    ground_to_image,
)
from dltlab.core.decomposition import METHODS as DEC_METHODS
from dltlab.core.dlt import METHODS, NearDegenerateWarning, dlt_from_matrix
from dltlab.core.errors import DegenerateError, InputError


def test_dlt_projection_equals_collinearity(rng):
    for _ in range(50):
        iop, eop, X = random_camera(rng)
        np.testing.assert_allclose(dlt_project(dlt_from_orientation(iop, eop), X),
                                   ground_to_image(X, iop, eop), rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize("method", METHODS)
def test_round_trip_iop_eop_dlt_iop_eop_every_estimator_and_decomposition(method, rng):
    for _ in range(60):
        iop, eop, X = random_camera(rng)
        xy = ground_to_image(X, iop, eop)
        est = estimate_dlt(X, xy, method=method)
        for m in DEC_METHODS:
            d = decompose(est.L, m, XYZ=X)
            assert_camera_close(d.iop(), d.eop(), iop, eop, rtol=1e-9)


@pytest.mark.parametrize("sign_rule", ["det", "depth"])
def test_round_trip_from_exact_dlt_every_sign_rule(sign_rule, rng):
    for _ in range(100):
        iop, eop, X = random_camera(rng)
        L = dlt_from_orientation(iop, eop)
        for m in DEC_METHODS:
            d = decompose(L, m, sign_rule=sign_rule, XYZ=X)
            assert d.sign_rule == sign_rule
            assert_camera_close(d.iop(), d.eop(), iop, eop, rtol=1e-9)


def test_round_trip_near_gimbal_lock(rng):
    for phi in (np.pi / 2 - 1e-7, -np.pi / 2 + 1e-7, np.pi / 2 - 1e-3):
        iop = Iop(1.0, -2.0, 100.0, 101.0, 0.002)
        eop = Eop(10.0, -20.0, 30.0, 0.4, phi, -0.7)
        L = dlt_from_orientation(iop, eop)
        for m in DEC_METHODS:
            d = decompose(L, m)
            np.testing.assert_allclose(d.R, eop.R_image_to_ground, atol=1e-9)
            np.testing.assert_allclose(d.X0, eop.centre, atol=1e-9)


def test_batch_equals_single_normalized_estimate(rng):
    cams = [random_camera(rng) for _ in range(40)]
    X = np.stack([c[2] for c in cams])
    xy = np.stack([ground_to_image(c[2], c[0], c[1]) for c in cams])
    xy_noisy = xy + rng.normal(0, 0.01, xy.shape)
    Lb = estimate_dlt_batch(X, xy_noisy)
    for i in range(len(cams)):
        Ls = estimate_dlt(X[i], xy_noisy[i], method="normalized").L
        P_b, P_s = np.append(Lb[i], 1), np.append(Ls, 1)
        assert np.abs(P_b - P_s).max() <= 1e-9 * np.abs(P_s).max()
    # and batched decomposition equals the per-camera one
    d = decompose(Lb, "closed_form", XYZ=X)
    for i in range(len(cams)):
        di = decompose(Lb[i], "closed_form", XYZ=X[i])
        np.testing.assert_allclose(d.K[i], di.K, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(d.X0[i], di.X0, rtol=1e-12)


def test_estimators_differ_on_noisy_data_within_their_precision_and_agree_on_exact(rng):
    """The three estimators minimise different algebraic errors, so on noisy data they
    give different DLTs; all three are consistent, so the differences stay within a few
    predicted standard deviations. On exact data they agree to rounding."""
    for _ in range(20):
        iop, eop, X = random_camera(rng)
        xy = ground_to_image(X, iop, eop)
        noisy = xy + rng.normal(0, 0.02, xy.shape)
        ests = [estimate_dlt(X, noisy, method=m) for m in METHODS]
        std = ests[1].std
        for e in (ests[0], ests[2]):
            ratio = np.abs(e.L - ests[1].L) / std
            assert 1e-6 < ratio.max() < 4, (e.method, ratio.max())
        Le = [estimate_dlt(X, xy, method=m).L for m in METHODS]
        for L in Le[1:]:
            np.testing.assert_allclose(L, Le[0], rtol=1e-8, atol=1e-12)


def _reproject(L, X):
    """The slides' DLT equations written out, independently of core's dlt_project."""
    den = L[8] * X[:, 0] + L[9] * X[:, 1] + L[10] * X[:, 2] + 1.0
    return np.column_stack([(L[0] * X[:, 0] + L[1] * X[:, 1] + L[2] * X[:, 2] + L[3]) / den,
                            (L[4] * X[:, 0] + L[5] * X[:, 1] + L[6] * X[:, 2] + L[7]) / den])


def test_statistics_residuals_sigma0_covariance(rng):
    """Residuals and sigma0 against the slides' equations; the covariance against the
    spread of the estimate over repeated noise (300 trials: the sample std of a std is
    about 4 %, so 20 % is a wide but failing bound)."""
    iop, eop, X = random_camera(rng)
    X = np.concatenate([X, X + 5.0])  # 24 points
    xy = ground_to_image(X, iop, eop)
    sigma = 0.01
    noisy = xy + rng.normal(0, sigma, xy.shape)
    est = estimate_dlt(X, noisy)
    res = noisy - _reproject(est.L, X)
    np.testing.assert_allclose(est.residuals, res, rtol=1e-9, atol=1e-12)
    assert est.sigma0 == pytest.approx(np.sqrt((res ** 2).sum() / (2 * len(X) - 11)), rel=1e-9)
    assert 0.5 * sigma < est.sigma0 < 1.5 * sigma
    Ls = np.array([estimate_dlt(X, xy + rng.normal(0, sigma, xy.shape)).L for _ in range(300)])
    predicted = np.sqrt(np.diag(est.cov)) * sigma / est.sigma0     # at the true noise level
    np.testing.assert_allclose(Ls.std(axis=0), predicted, rtol=0.2)


# ------------------------------------------------------------------ bad input
def _field(n, rng):
    return rng.uniform(-10, 10, (n, 3)) + [0, 0, -100]


def test_refuses_fewer_than_six_points(rng):
    with pytest.raises(InputError, match="at least 6"):
        estimate_dlt(_field(5, rng), rng.normal(size=(5, 2)))


def test_refuses_coplanar_and_collinear(rng):
    X = _field(10, rng)
    X[:, 2] = 3.0
    with pytest.raises(DegenerateError, match="coplanar"):
        estimate_dlt(X, rng.normal(size=(10, 2)))
    t = rng.uniform(0, 1, 10)
    line = np.column_stack([t, 2 * t, 3 * t])
    with pytest.raises(DegenerateError, match="collinear"):
        estimate_dlt(line, rng.normal(size=(10, 2)))
    with pytest.raises(DegenerateError, match="coplanar"):
        estimate_dlt_batch(np.stack([X, X]), rng.normal(size=(2, 10, 2)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_refuses_nan_and_inf(bad, rng):
    X = _field(8, rng)
    xy = rng.normal(size=(8, 2))
    X[3, 1] = bad
    with pytest.raises(InputError, match=r"NaN or inf \(first at index \(3, 1\)\)"):
        estimate_dlt(X, xy)
    X[3, 1] = 0
    xy[2, 0] = bad
    with pytest.raises(InputError, match="NaN or inf"):
        estimate_dlt(X, xy)
    with pytest.raises(InputError, match="NaN or inf"):
        estimate_dlt_batch(X[None], xy[None])


def test_refuses_duplicate_ids_and_mismatched_counts(rng):
    X = _field(8, rng)
    with pytest.raises(InputError, match=r"duplicate point id\(s\): \['7'\]"):
        estimate_dlt(X, rng.normal(size=(8, 2)), ids=["1", "2", "3", "4", "5", "6", "7", "7"])
    with pytest.raises(InputError, match="8 control points but 7 observations"):
        estimate_dlt(X, rng.normal(size=(7, 2)))
    with pytest.raises(InputError, match="shape"):
        estimate_dlt(X[:, :2], rng.normal(size=(8, 2)))
    with pytest.raises(InputError, match="unknown DLT method"):
        estimate_dlt(X, rng.normal(size=(8, 2)), method="svd")


def test_warns_when_near_degenerate_with_condition_number(rng):
    iop, eop = Iop.simple(0, 0, 100), Eop(0, 0, 1000, 0, 0, 0)
    X = np.column_stack([rng.uniform(-300, 300, (12, 2)), rng.uniform(-1e-5, 1e-5, 12)])
    xy = ground_to_image(X, iop, eop)
    with pytest.warns(NearDegenerateWarning, match=r"condition number \d"):
        est = estimate_dlt(X, xy)
    assert est.condition_number > 1e7 and est.warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        X[:, 2] = rng.uniform(-50, 50, 12)
        estimate_dlt(X, ground_to_image(X, iop, eop))


def test_l12_cannot_be_imposed_when_origin_is_on_the_principal_plane():
    P = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]])
    with pytest.raises(InputError, match="principal plane"):
        dlt_from_matrix(P)
