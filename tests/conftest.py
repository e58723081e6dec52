"""Shared test helpers: seeded random cameras and equivalence checks."""

import numpy as np
import pytest

from dltlab.core import Eop, Iop
from dltlab.core.rotation import wrap_angle


def random_camera(rng, alpha=True, offset=(0.0, 0.0, 0.0)):
    """A random camera (Iop in mm, Eop in m) and 12 ground points in front of it, not coplanar."""
    c = rng.uniform(20, 200)
    iop = Iop(rng.uniform(-0.2, 0.2) * c, rng.uniform(-0.2, 0.2) * c, c * rng.uniform(0.9, 1.1),
              c * rng.uniform(0.9, 1.1), rng.uniform(-0.01, 0.01) if alpha else 0.0)
    eop = Eop(*(np.asarray(offset) + rng.uniform(-500, 500, 3)).tolist(),
              rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 1.4), rng.uniform(-np.pi, np.pi))
    n = 12
    v = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n), -np.ones(n)])
    v *= rng.uniform(50, 150, n)[:, None]
    XYZ = eop.centre + v @ eop.R_image_to_ground.T
    return iop, eop, XYZ


def assert_camera_close(iop, eop, iop_ref, eop_ref, rtol=1e-9):
    """IOP/EOP equal to the reference: lengths relative to c and to the camera distance,
    angles (wrapped to (-pi, pi]) and alpha absolute."""
    c = iop_ref.cx
    for name in ("xp", "yp", "cx", "cy"):
        assert abs(getattr(iop, name) - getattr(iop_ref, name)) <= rtol * c, name
    assert abs(iop.alpha - iop_ref.alpha) <= rtol, "alpha"
    dist = max(1.0, float(np.linalg.norm(eop_ref.centre)))
    assert np.abs(eop.centre - eop_ref.centre).max() <= rtol * dist, (eop.centre, eop_ref.centre)
    R, R_ref = eop.R_image_to_ground, eop_ref.R_image_to_ground
    assert np.abs(R - R_ref).max() <= rtol, "R"
    for a in ("omega_rad", "phi_rad", "kappa_rad"):
        assert abs(float(wrap_angle(getattr(eop, a) - getattr(eop_ref, a)))) <= 10 * rtol, a


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
