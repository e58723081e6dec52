"""The projection covariance of a refined camera (``core.uncertainty``) against the spread
of seeded noisy refinements: at the control, between it and far outside it."""

import numpy as np
import pytest

from dltlab.core import Distortion, Eop, Iop, project, refine
from dltlab.core.errors import InputError
from dltlab.core.resection import IOP_NAMES, Resection
from dltlab.core.uncertainty import projection_covariance

SIGMA_MM = 0.002
TRIALS = 80


def _field(rng, n=16):
    """A camera with a lens and n control points on three depths in the central half of the
    image, and test points: at the control, in the image's corners, and farther off."""
    iop = Iop(0.05, -0.03, 16.0, 16.1, 0.0)
    eop = Eop.from_degrees(0.3, -0.2, 10.0, 4.0, -3.0, 20.0)
    dist = Distortion(k1=-0.15, k2=0.05)
    xy = rng.uniform(-3.5, 3.5, (n, 2))                 # the image is 12 x 8 mm
    depth = rng.choice([8.0, 9.0, 10.0], n)

    def ground(xy_img, d):
        v = np.column_stack([xy_img - [iop.xp, iop.yp], -np.full(len(xy_img), iop.cx)]) * (d / iop.cx)[:, None]
        return eop.centre + v @ eop.R_image_to_ground.T
    X = ground(xy, depth)
    corners = np.array([[5.0, 3.3], [-5.0, 3.3], [5.0, -3.3], [-5.0, -3.3], [0.0, 0.0], [2.0, -1.0]])
    T = ground(corners, np.full(len(corners), 9.0))
    return iop, eop, dist, X, T


@pytest.mark.parametrize("free_dist", [(), ("k1", "k2")])
def test_the_predicted_sigma_is_the_spread_of_noisy_refinements(rng, free_dist):
    """Over TRIALS seeded noisy refinements (IOP and EOP free, and k1 k2 in the second
    case), the std of each test point's image matches the sigma predicted from one
    refinement's covariance to within 25 % (a std from 80 samples is good to 8 %), in the
    corners the control leaves empty too. (With k3 free as well, on control this central,
    single refinements wander to k3 of tens, where the first-order propagation no longer
    describes them.)"""
    iop, eop, dist, X, T = _field(rng)
    xy = project(X, iop, eop, dist).xy
    images, predicted = [], []
    for _ in range(TRIALS):
        # the lens held as it is, or k1 k2 free from it
        r = refine(X, xy + rng.normal(0, SIGMA_MM, xy.shape), iop, eop, free_iop=IOP_NAMES + free_dist, dist=dist)
        images.append(project(T, r.iop, r.eop, r.dist).xy)
        predicted.append(np.sqrt(np.trace(projection_covariance(r, T), axis1=1, axis2=2)))
    images = np.array(images)
    spread = np.sqrt(images.var(axis=0, ddof=1).sum(axis=1))
    ratio = np.median(predicted, axis=0) / spread
    assert np.all((0.75 < ratio) & (ratio < 1.25)), ratio
    if free_dist:       # the corners, outside the control, are the uncertain part
        assert spread[:4].min() > 3 * spread[4]


def test_an_unknown_covariance_is_refused():
    iop, eop = Iop(0, 0, 10, 10), Eop.from_degrees(0, 0, 10, 0, 0, 0)
    r = Resection(iop, eop, ("X0",), np.full((1, 1), np.inf), 0.0, np.zeros((3, 2)), 0)
    with pytest.raises(InputError, match="covariance is unknown"):
        projection_covariance(r, [[0.0, 0.0, 0.0]])


def test_a_point_without_an_image_is_refused():
    iop, eop = Iop(0, 0, 10, 10), Eop.from_degrees(0, 0, 10, 0, 0, 0)
    r = Resection(iop, eop, ("X0",), np.eye(1), 0.0, np.zeros((3, 2)), 0)
    with pytest.raises(InputError, match="no image"):
        projection_covariance(r, [[0.0, 0.0, 20.0]])         # behind the camera
