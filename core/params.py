"""Interior and exterior orientation, and the calibration matrix K.

Units: IOP lengths (xp, yp, cx, cy) in image units (mm for the seed's comparator);
alpha dimensionless (the slides' linearised non-orthogonality, radians to first order);
X0, Y0, Z0 in ground units; angles in radians. Frames: see ``dltlab.core``.

K (slides "Collinearity Equations -> DLT"):
    K = [[-cx, -alpha*cx, xp], [0, -cy, yp], [0, 0, 1]]
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ._validate import finite
from .errors import InputError
from .rotation import rotation_from_opk


@dataclass(frozen=True)
class Iop:
    """Interior orientation in the DLT's general form. With cx = cy = c and alpha = 0
    this is the collinearity equations' (xp, yp, c)."""

    xp: float
    yp: float
    cx: float
    cy: float
    alpha: float = 0.0

    def __post_init__(self):
        vals = np.array([self.xp, self.yp, self.cx, self.cy, self.alpha], dtype=float)
        if not np.all(np.isfinite(vals)):
            raise InputError(f"IOP must be finite; got {self}")
        if self.cx <= 0 or self.cy <= 0:
            raise InputError(f"principal distances must be > 0; got cx={self.cx}, cy={self.cy}")

    @classmethod
    def simple(cls, xp: float, yp: float, c: float) -> "Iop":
        return cls(xp, yp, c, c, 0.0)

    @property
    def K(self) -> np.ndarray:
        return calibration_matrix(self.xp, self.yp, self.cx, self.cy, self.alpha)

    def as_array(self) -> np.ndarray:
        return np.array([self.xp, self.yp, self.cx, self.cy, self.alpha])


@dataclass(frozen=True)
class Eop:
    """Exterior orientation: perspective centre (ground units) and omega-phi-kappa (rad)."""

    X0: float
    Y0: float
    Z0: float
    omega_rad: float
    phi_rad: float
    kappa_rad: float

    def __post_init__(self):
        if not np.all(np.isfinite(self.as_array())):
            raise InputError(f"EOP must be finite; got {self}")

    @classmethod
    def from_degrees(cls, X0: float, Y0: float, Z0: float, omega_deg: float, phi_deg: float,
                     kappa_deg: float) -> "Eop":
        return cls(X0, Y0, Z0, *np.radians([omega_deg, phi_deg, kappa_deg]).tolist())

    @property
    def centre(self) -> np.ndarray:
        return np.array([self.X0, self.Y0, self.Z0])

    @property
    def R_image_to_ground(self) -> np.ndarray:
        return rotation_from_opk(self.omega_rad, self.phi_rad, self.kappa_rad)

    def as_array(self) -> np.ndarray:
        return np.array([self.X0, self.Y0, self.Z0, self.omega_rad, self.phi_rad, self.kappa_rad])


def calibration_matrix(xp: ArrayLike, yp: ArrayLike, cx: ArrayLike, cy: ArrayLike,
                       alpha: ArrayLike = 0.0) -> np.ndarray:
    """K of the slides, broadcast over leading axes; returns (..., 3, 3)."""
    xp, yp, cx, cy, alpha = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (xp, yp, cx, cy, alpha)))
    finite(np.stack([xp, yp, cx, cy, alpha]), "IOP")
    K = np.zeros(xp.shape + (3, 3))
    K[..., 0, 0] = -cx
    K[..., 0, 1] = -alpha * cx
    K[..., 0, 2] = xp
    K[..., 1, 1] = -cy
    K[..., 1, 2] = yp
    K[..., 2, 2] = 1.0
    return K


def iop_from_calibration_matrix(K: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(xp, yp, cx, cy, alpha) arrays from K (..., 3, 3) in the slides' form (K33 = 1)."""
    K = np.asarray(K, dtype=float)
    cx = -K[..., 0, 0]
    return K[..., 0, 2], K[..., 1, 2], cx, -K[..., 1, 1], -K[..., 0, 1] / cx
