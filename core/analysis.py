"""The slides' "Final Analysis", quantified.

Perspective centre: X0 is the intersection of the three planes
    L1 X + L2 Y + L3 Z = -L4,  L5 X + L6 Y + L7 Z = -L8,  L9 X + L10 Y + L11 Z = -1
with normals n1 = (L1, L2, L3), n2 = (L5, L6, L7), n3 = (L9, L10, L11), the rows of D.
With xp = yp = 0 and alpha = 0 the rows are lambda (-cx r1', -cy r2', r3') (orthogonal);
with xp, yp != 0 rows 1 and 2 gain xp r3' and yp r3' and tilt towards row 3: the planes
meet at smaller angles and D^-1 (used for X0 and for R = lambda D^-1 K) is less well
defined. Figures:
  ``normal_angles_deg``   angles between n1-n2, n1-n3, n2-n3 (90 deg is best);
  ``condition_numbers``   cond(D) and cond of D with unit rows (geometry only);
  ``parameter_correlations`` correlations of the 11 IOP/EOP from the collinearity
                          refinement's cofactor matrix (independent of sigma).
"""

import numpy as np
from numpy.typing import ArrayLike

from .dlt import dlt_matrix
from .resection import Resection


def normal_angles_deg(L: ArrayLike) -> dict[str, np.ndarray]:
    """Angles (degrees) between the plane normals: dict with '12', '13', '23'."""
    D = dlt_matrix(L)[..., :, :3]
    n = D / np.linalg.norm(D, axis=-1, keepdims=True)
    out = {}
    for a, b in ((0, 1), (0, 2), (1, 2)):
        c = np.clip(np.abs((n[..., a, :] * n[..., b, :]).sum(-1)), 0, 1)
        out[f"{a + 1}{b + 1}"] = np.degrees(np.arccos(c))
    return out


def condition_numbers(L: ArrayLike) -> dict[str, np.ndarray]:
    D = dlt_matrix(L)[..., :, :3]
    n = D / np.linalg.norm(D, axis=-1, keepdims=True)
    return {"cond_D": np.linalg.cond(D), "cond_D_unit_rows": np.linalg.cond(n)}


def parameter_correlations(resection: Resection) -> tuple[tuple[str, ...], np.ndarray, list[tuple[str, str, float]]]:
    """(names, correlation matrix, strongest pairs [(a, b, r)] by |r|, descending)."""
    C = resection.correlation()
    names = resection.free
    pairs = [(names[i], names[j], float(C[i, j]))
             for i in range(len(names)) for j in range(i + 1, len(names))]
    pairs.sort(key=lambda t: -abs(t[2]))
    return names, C, pairs
