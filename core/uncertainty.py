"""Where a recovered camera can be trusted: the covariance of its projection of any point.

A refinement (``resection.refine`` or ``resect``) gives the covariance C of its free
parameters (IOP, EOP and distortion coefficients, with their correlations). The image of
a ground point X through the camera is x(p); to first order its covariance is

    Cov(x) = J C J^T,   J = dx/dp at the solution (2 x u, central differences),

so a point far from the control, or in a corner the targets left empty, gets the large
uncertainty that correlated coefficients (k2 and k3, say) extrapolate there: what a
per-parameter sigma does not show (mrcal's documentation makes the same point). Units are
the image's (mm, as the refinement's); sigma_px = sqrt(trace Cov) / pitch.
"""

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_points
from .collinearity import project
from .distortion import Distortion
from .errors import InputError
from .resection import DIST_NAMES, EOP_NAMES, IOP_NAMES


def _camera(res, names, p):
    """(iop, eop, dist) of ``res`` with the parameters ``names`` set to ``p``."""
    iop_kw = {n: v for n, v in zip(names, p) if n in IOP_NAMES}
    eop_kw = {n: v for n, v in zip(names, p) if n in EOP_NAMES}
    dist_kw = {n: v for n, v in zip(names, p) if n in DIST_NAMES}
    dist = res.dist if res.dist is not None or not dist_kw else Distortion()
    return (dataclasses.replace(res.iop, **iop_kw), dataclasses.replace(res.eop, **eop_kw),
            dataclasses.replace(dist, **dist_kw) if dist_kw else dist)


def _value(res, name):
    for obj, names in ((res.iop, IOP_NAMES), (res.eop, EOP_NAMES), (res.dist, DIST_NAMES)):
        if name in names:
            return float(getattr(obj, name))
    raise InputError(f"unknown parameter {name!r}")


def projection_covariance(res, XYZ: ArrayLike) -> np.ndarray:
    """(N, 2, 2) covariance, image units squared, of the images of ground points ``XYZ``
    (N, 3) through the refined camera ``res`` (a ``resection.Resection``), propagated from
    its parameters' covariance. Raises InputError where that covariance is unknown (no
    redundancy) or a point has no image (behind the camera, beyond the lens's fold)."""
    X = as_points(XYZ, 3, "ground points")
    C = np.asarray(res.cov, float)
    if not np.all(np.isfinite(C)):
        raise InputError("the refinement's covariance is unknown (no redundancy): no projection uncertainty")
    names = tuple(res.free)
    p0 = np.array([_value(res, n) for n in names])
    base = project(X, *_camera(res, names, p0))
    if not base.imaged.all():
        bad = np.flatnonzero(~base.imaged)
        raise InputError(f"{len(bad)} point(s) have no image through the camera (indices {bad[:10].tolist()})")
    h = np.finfo(float).eps ** (1 / 3) * np.maximum(1.0, np.abs(p0))
    J = np.empty((len(X), 2, len(names)))
    for k in range(len(names)):
        e = np.zeros_like(p0)
        e[k] = h[k]
        J[:, :, k] = (project(X, *_camera(res, names, p0 + e)).xy
                      - project(X, *_camera(res, names, p0 - e)).xy) / (2 * h[k])
    return np.einsum("nij,jk,nlk->nil", J, C, J)
