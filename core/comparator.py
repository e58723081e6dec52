"""Comparator (machine) coordinates to image coordinates and back.

Slides "Collinearity Equations -> DLT": the DLT absorbs an affine transformation between
the comparator/machine system and the image system, made of
    two shifts                 (compensated through xp, yp),
    a rotation theta           (compensated through kappa),
    a non-orthogonality alpha  (the shear term of K),
    two scale factors sx, sy   (cx = c sx, cy = c sy).

Model, for ideal image coordinates i = (x, y) (orthogonal axes, image units) and machine
coordinates m = (xm, ym):
    m = t + S N(alpha) R(theta) i,   S = diag(sx, sy),
    N(alpha) = [[1, alpha], [0, 1]],  R(theta) = [[cos, -sin], [sin, cos]]
N is the slides' linearised non-orthogonality: the exact matrix for comparator axes at
90 deg + alpha is [[1, tan alpha], [0, 1/cos alpha]], which differs by O(alpha^2) and
is equally representable by the DLT (alpha -> tan alpha, cy -> cy / cos alpha).

``fold_into_dlt`` gives the DLT-form IOP and EOP (xp, yp, cx, cy, alpha; kappa) such that
``collinearity.project`` with them equals ``image_to_machine`` of the ideal projection.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_points
from .errors import InputError
from .params import Eop, Iop
from .rotation import opk_from_rotation


@dataclass(frozen=True)
class ComparatorAffine:
    """Image -> machine affine. Shifts in machine units, theta and alpha in radians."""

    shift_x: float = 0.0
    shift_y: float = 0.0
    theta_rad: float = 0.0
    alpha: float = 0.0
    scale_x: float = 1.0
    scale_y: float = 1.0

    def __post_init__(self):
        if not (self.scale_x > 0 and self.scale_y > 0):
            raise InputError(f"comparator scales must be > 0; got {self.scale_x}, {self.scale_y}")

    def matrix(self) -> np.ndarray:
        """The 2x2 linear part A = S N R, machine = t + A image."""
        c, s = np.cos(self.theta_rad), np.sin(self.theta_rad)
        S = np.diag([self.scale_x, self.scale_y])
        N = np.array([[1.0, self.alpha], [0.0, 1.0]])
        return S @ N @ np.array([[c, -s], [s, c]])

    @property
    def shift(self) -> np.ndarray:
        return np.array([self.shift_x, self.shift_y])


def image_to_machine(xy_image: ArrayLike, affine: ComparatorAffine) -> np.ndarray:
    """Ideal image coordinates (N, 2) to machine coordinates (N, 2)."""
    xy = as_points(xy_image, 2, "image coordinates")
    return affine.shift + xy @ affine.matrix().T


def machine_to_image(xy_machine: ArrayLike, affine: ComparatorAffine) -> np.ndarray:
    """Machine coordinates (N, 2) to ideal image coordinates (N, 2)."""
    m = as_points(xy_machine, 2, "machine coordinates")
    return np.linalg.solve(affine.matrix(), (m - affine.shift).T).T


def fold_into_dlt(c: float, xp_image: float, yp_image: float, eop: Eop,
                  affine: ComparatorAffine) -> tuple[Iop, Eop]:
    """Camera (c, principal point in image coordinates, EOP) seen through a comparator
    affine, as the DLT's IOP (machine units) and EOP (kappa absorbs theta).

    Derivation: ideal i = p + (-c) (v_x, v_y) / v_z with v = R^T dX. Rotating the image
    plane by theta equals rotating the camera about its z axis: R(theta) (v_x, v_y) are
    the first two components of Rz(theta) v, and R Rz(theta)^T has kappa' = kappa - theta.
    Then m = t + S N R(theta) p + S N (-c) (Rz v)_xy / v_z, which is the DLT form with
    xp, yp = t + S N R(theta) p, cx = c sx, cy = c sy and shear alpha.
    """
    if not c > 0:
        raise InputError(f"principal distance c must be > 0; got {c}")
    pp = image_to_machine(np.array([[xp_image, yp_image]]), affine)[0]
    ct, st = np.cos(affine.theta_rad), np.sin(affine.theta_rad)
    Rz = np.array([[ct, -st, 0.0], [st, ct, 0.0], [0.0, 0.0, 1.0]])
    R_new = eop.R_image_to_ground @ Rz.T
    omega, phi, kappa = (float(a) for a in opk_from_rotation(R_new))
    # S N = [[sx, sx*alpha], [0, sy]]: row 1 is cx*(v_x + alpha v_y), which is K's
    # -alpha*cx shear term with the same alpha.
    iop = Iop(float(pp[0]), float(pp[1]), c * affine.scale_x, c * affine.scale_y, affine.alpha)
    return iop, Eop(eop.X0, eop.Y0, eop.Z0, omega, phi, kappa)
