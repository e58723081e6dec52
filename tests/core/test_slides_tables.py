"""The seed's printed tables, reproduced to their printed digits."""

import numpy as np
import pytest

from dltlab.core import decomposition, dlt_from_orientation
from dltlab.core.slides import experiments
from dltlab.core.slides import printed as seed

CHECKS = experiments.reproduce_tables()


@pytest.mark.parametrize("check", [c for c in CHECKS if c.printed is not None],
                         ids=lambda c: f"{c.table}-{c.experiment}")
def test_printed_table_matches_to_printed_digits(check):
    assert check.computed.shape == check.printed.shape
    assert check.ok, f"max |diff| {check.max_abs_diff:.3g} at {check.decimals} decimals"


def test_every_printed_table_is_checked():
    printed = {(t, e) for t, v in seed.PRINTED.items() for e in ("exp1", "exp2") if e in v}
    checked = {(c.table, c.experiment) for c in CHECKS if c.printed is not None}
    assert printed == checked


def test_tolerance_is_tight_enough_to_fail():
    c = next(c for c in CHECKS if c.table == "perspective_centre" and c.experiment == "exp1")
    moved = experiments.TableCheck(c.table, c.experiment, c.printed, c.computed + 1e-8, c.decimals)
    assert not moved.ok
    # 1000 exactly (the true X0) does not match the printed 999.99998323: the slides
    # decomposed the rounded DLT, and so do we.
    exact = experiments.TableCheck(c.table, c.experiment, c.printed, np.array([1000.0, 1000.0, 2000.0]), 8)
    assert not exact.ok


@pytest.mark.parametrize("exp", ["exp1", "exp2"])
def test_factorization2_printed_rotation_is_a_reflection_and_is_corrected(exp):
    d = decomposition.decompose_factorization(experiments.printed_dlt(exp), XYZ=experiments.seed_points())
    assert np.linalg.det(d.R_raw) == pytest.approx(-1, abs=1e-7)
    assert np.linalg.det(d.R) == pytest.approx(1, abs=1e-7)
    # the reflection is exactly the third column's sign: R_raw = R diag(1, 1, -1)
    np.testing.assert_allclose(d.R_raw, d.R * [1, 1, -1], atol=1e-12)
    np.testing.assert_allclose(d.K_raw, d.K * [-1, -1, 1], atol=1e-12)


@pytest.mark.parametrize("exp", ["exp1", "exp2"])
def test_cholesky_of_DDt_is_not_lambda_K(exp):
    L = experiments.printed_dlt(exp)
    G = decomposition.naive_cholesky_factor(L)
    D = decomposition.dlt_matrix(L)[:, :3]
    np.testing.assert_allclose(G @ G.T, D @ D.T, rtol=1e-12)   # a factor of D D^T ...
    d = decomposition.decompose_closed_form(L)
    lamK = d.lam * d.K
    np.testing.assert_allclose(lamK @ lamK.T, D @ D.T, rtol=1e-10)
    assert np.abs(np.triu(G, 1)).max() == 0                   # ... but lower triangular,
    assert np.abs(np.tril(lamK, -1)).max() == 0               # where lambda K is upper
    assert np.all(np.diag(G) > 0) and lamK[2, 2] < 0          # and the signs differ
    if exp == "exp2":
        # xp = yp = 20 mm: the off-diagonal terms land on the wrong side of the diagonal
        assert np.abs(np.tril(G, -1)).max() > 1e-3
        K_wrong = G / G[2, 2]
        assert abs(K_wrong[0, 2]) < 1e-3 < abs(d.K[0, 2])      # it loses xp altogether
    else:
        # xp = yp = alpha = 0: K is diagonal, so G = |lambda K| up to rounding. The naive
        # factorisation only looks right when K has no off-diagonal terms.
        np.testing.assert_allclose(G, np.abs(np.diag(np.diag(lamK))), atol=1e-7)


def test_every_method_gives_the_printed_factorization1_values():
    X = experiments.seed_points()
    for exp in ("exp1", "exp2"):
        L = experiments.printed_dlt(exp)
        K = np.array(seed.PRINTED["K_factorization1"][exp])
        R = np.array(seed.PRINTED["R_factorization1"][exp])
        for m in decomposition.METHODS:
            d = decomposition.decompose(L, m, XYZ=X)
            assert np.abs(d.K - K).max() <= 5e-9, m
            assert np.abs(d.R - R).max() <= 5e-9, m


def test_exp2_is_measurably_weaker_than_exp1():
    a = experiments.seed_analysis()
    a1, a2 = a["exp1"], a["exp2"]
    assert min(a1["normal_angles_deg"].values()) == pytest.approx(90, abs=1e-9)
    assert min(a2["normal_angles_deg"].values()) < 83
    # cond(D) with unit rows, recomputed here from each experiment's exact DLT: 1 for Exp. 1
    # (orthogonal plane normals), larger for Exp. 2
    for a, exp in ((a1, "exp1"), (a2, "exp2")):
        L = dlt_from_orientation(*experiments.seed_camera(exp))
        D = L[[0, 1, 2, 4, 5, 6, 8, 9, 10]].reshape(3, 3)
        D = D / np.linalg.norm(D, axis=1, keepdims=True)
        assert a["condition"]["cond_D_unit_rows"] == pytest.approx(np.linalg.cond(D), rel=1e-9)
    assert a1["condition"]["cond_D_unit_rows"] == pytest.approx(1.0, abs=1e-12)
    assert a2["condition"]["cond_D_unit_rows"] > 1.2
    assert a2["condition"]["cond_D"] > a1["condition"]["cond_D"]
    assert a2["rounding_pc_error_norm_m"] > 2 * a1["rounding_pc_error_norm_m"]
    # but image-noise precision is the same: a principal-point shift only translates the image
    assert a2["predicted_std"]["X0"] == pytest.approx(a1["predicted_std"]["X0"], rel=1e-6)
