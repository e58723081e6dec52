"""Refinement by the collinearity equations (space resection, optionally self-calibrating).

Non-linear least squares on image residuals
    r_i = x_i - x(X_i; IOP, EOP)   (``collinearity.project``, the DLT's general form)
over the EOP (X0, Y0, Z0, omega, phi, kappa) and any subset of the IOP (xp, yp, cx, cy,
alpha), started from a DLT decomposition; scipy.optimize.least_squares (trust region
reflective, x_scale="jac"). With all five IOP free the model has the DLT's 11 degrees
of freedom and minimises the geometric instead of the algebraic error.

Statistics: sigma0^2 = r^T r / (2N - u) with u free parameters; covariance
sigma0^2 (J^T J)^-1 with J the Jacobian at the solution; the standard deviation of each
parameter is the square root of its diagonal element. If ``sigma_image`` is given, it is
used as the a-priori sigma instead of sigma0 (useful for exact data, where sigma0 = 0).
Units: IOP in image units, X0..Z0 in ground units, angles in radians (``std`` likewise).
"""

from collections.abc import Collection, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .collinearity import project
from .dlt import check_control
from .errors import DegenerateError, InputError
from .params import Eop, Iop

IOP_NAMES = ("xp", "yp", "cx", "cy", "alpha")
EOP_NAMES = ("X0", "Y0", "Z0", "omega_rad", "phi_rad", "kappa_rad")
PARAM_NAMES = IOP_NAMES + EOP_NAMES


@dataclass
class Resection:
    iop: Iop
    eop: Eop
    free: tuple               # names of the estimated parameters, in ``cov`` order
    cov: np.ndarray           # (u, u)
    sigma0: float             # a-posteriori, image units
    residuals: np.ndarray     # (N, 2)
    iterations: int

    @property
    def std(self) -> dict[str, float]:
        """{name: standard deviation} for the free parameters; fixed ones are 0."""
        s = dict.fromkeys(PARAM_NAMES, 0.0)
        s.update(zip(self.free, np.sqrt(np.diag(self.cov)).tolist()))
        return s

    def correlation(self) -> np.ndarray:
        d = np.sqrt(np.diag(self.cov))
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.cov / np.outer(d, d)


def _vector(iop, eop):
    return np.concatenate([iop.as_array(), eop.as_array()])


def _unpack(v):
    return Iop(*v[:5]), Eop(*v[5:])


def refine(XYZ: ArrayLike, xy: ArrayLike, iop0: Iop, eop0: Eop, free_iop: Collection[str] = IOP_NAMES,
           sigma_image: float | None = None, ids: Iterable | None = None) -> Resection:
    """Refine EOP and the IOP named in ``free_iop`` from control XYZ (N, 3), xy (N, 2)."""
    XYZ, xy = check_control(XYZ, xy, ids)
    unknown = set(free_iop) - set(IOP_NAMES)
    if unknown:
        raise InputError(f"unknown IOP name(s) {sorted(unknown)}; choose from {IOP_NAMES}")
    free = tuple(n for n in IOP_NAMES if n in free_iop) + EOP_NAMES
    idx = np.array([PARAM_NAMES.index(n) for n in free])
    v0 = _vector(iop0, eop0)
    if 2 * len(XYZ) < len(free):
        raise InputError(f"{len(free)} unknowns but only {2 * len(XYZ)} observations")

    def residuals(p):
        v = v0.copy()
        v[idx] = p
        if not (v[2] > 0 and v[3] > 0):
            return np.full(2 * len(XYZ), 1e6)
        proj = project(XYZ, *_unpack(v))
        if not proj.in_front.all():
            return np.full(2 * len(XYZ), 1e6)
        return (xy - proj.xy).reshape(-1)

    from scipy.optimize import least_squares  # scipy only where refinement is used

    res = least_squares(residuals, v0[idx], method="trf", jac="3-point", x_scale="jac",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200 * len(idx))
    v = v0.copy()
    v[idx] = res.x
    iop, eop = _unpack(v)
    r = xy - project(XYZ, iop, eop).xy
    dof = 2 * len(XYZ) - len(free)
    sigma0 = float(np.sqrt((r ** 2).sum() / dof)) if dof > 0 else 0.0
    J = res.jac
    scale = np.linalg.norm(J, axis=0)
    if np.any(scale == 0):
        raise DegenerateError("a parameter does not affect the observations: cannot estimate it")
    Jn = J / scale
    s = np.linalg.svd(Jn, compute_uv=False)
    if s[-1] <= 1e-12 * s[0]:
        raise DegenerateError("the refinement's normal equations are singular for this configuration")
    sig = sigma0 if sigma_image is None else float(sigma_image)
    cov = sig ** 2 * np.linalg.inv(Jn.T @ Jn) / np.outer(scale, scale)
    return Resection(iop, eop, free, cov, sigma0, r, int(res.nfev))
