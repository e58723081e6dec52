import numpy as np
import pytest
from conftest import random_camera

from dltlab.core import decompose, estimate_dlt, ground_to_image, refine
from dltlab.core.errors import InputError
from dltlab.core.resection import PARAM_NAMES


def test_refinement_recovers_exact_camera_from_a_perturbed_start(rng):
    iop, eop, X = random_camera(rng)
    xy = ground_to_image(X, iop, eop)
    d = decompose(estimate_dlt(X, xy + rng.normal(0, 0.05, xy.shape)).L, XYZ=X)
    r = refine(X, xy, d.iop(), d.eop())
    np.testing.assert_allclose(r.iop.as_array(), iop.as_array(), atol=1e-7 * iop.cx)
    np.testing.assert_allclose(r.eop.as_array(), eop.as_array(), atol=1e-6)
    assert r.sigma0 < 1e-8


def test_reported_std_matches_empirical_spread_within_20_percent():
    rng = np.random.default_rng(7)
    iop, eop, X = random_camera(rng)
    X = np.concatenate([X, X[:, ::-1] * 0.5 + X.mean(0) * 0.5])  # 24 points
    X = X[np.argsort(rng.uniform(size=len(X)))]
    xy = ground_to_image(X, iop, eop)
    sigma = 0.002
    errs, stds = [], []
    for _ in range(300):
        obs = xy + rng.normal(0, sigma, xy.shape)
        d = decompose(estimate_dlt(X, obs).L, XYZ=X)
        r = refine(X, obs, d.iop(), d.eop())
        truth = np.concatenate([iop.as_array(), eop.as_array()])
        est = np.concatenate([r.iop.as_array(), r.eop.as_array()])
        errs.append(est - truth)
        stds.append([r.std[n] for n in PARAM_NAMES])
    empirical = np.std(errs, axis=0)
    predicted = np.mean(stds, axis=0)
    ratio = predicted / empirical
    assert np.all((ratio > 0.8) & (ratio < 1.2)), dict(zip(PARAM_NAMES, ratio.round(3)))


def test_eop_only_refinement_keeps_iop_fixed(rng):
    iop, eop, X = random_camera(rng)
    xy = ground_to_image(X, iop, eop) + rng.normal(0, 0.01, (len(X), 2))
    r = refine(X, xy, iop, eop, free_iop=())
    assert r.iop == iop and r.free == PARAM_NAMES[5:]
    assert r.std["cx"] == 0 and r.std["X0"] > 0


def test_refinement_bad_input(rng):
    iop, eop, X = random_camera(rng)
    xy = ground_to_image(X, iop, eop)
    with pytest.raises(InputError, match="unknown IOP"):
        refine(X, xy, iop, eop, free_iop=("f",))
    with pytest.raises(InputError, match="at least 6"):
        refine(X[:5], xy[:5], iop, eop)
