"""The one JSON vocabulary for a camera, with units in the keys.

The check's report and the dataset's ground truth write a camera as
    xp_mm, yp_mm, cx_mm, cy_mm   comparator millimetres (cx, cy > 0)
    alpha_rad                    the comparator's non-orthogonality (shear of K)
    X0, Y0, Z0                   ground units
    omega_deg, phi_deg, kappa_deg
and a parameter's standard deviation under the same key. Scene files use the same keys.
(The core commands ``dltlab forward|estimate|decompose`` keep xp, yp, cx, cy, alpha:
their image units are whatever the user's are.)
"""

import math

from .core import Eop, Iop

IOP_KEYS = ("xp_mm", "yp_mm", "cx_mm", "cy_mm", "alpha_rad")
EOP_KEYS = ("X0", "Y0", "Z0", "omega_deg", "phi_deg", "kappa_deg")
PARAMS = IOP_KEYS + EOP_KEYS
DIST_KEYS = ("k1", "k2", "p1", "p2", "k3")   # lens distortion, OpenCV's (dimensionless)
_ANGLES = ("omega", "phi", "kappa")
# core's parameter names (``core.resection``) under this vocabulary's keys
KEY_OF = {"xp": "xp_mm", "yp": "yp_mm", "cx": "cx_mm", "cy": "cy_mm", "alpha": "alpha_rad",
          **{k: k for k in ("X0", "Y0", "Z0", *DIST_KEYS)}, **{f"{a}_rad": f"{a}_deg" for a in _ANGLES}}


def iop_values(iop: Iop) -> dict:
    return {"xp_mm": iop.xp, "yp_mm": iop.yp, "cx_mm": iop.cx, "cy_mm": iop.cy, "alpha_rad": iop.alpha}


def eop_values(eop: Eop) -> dict:
    return {"X0": eop.X0, "Y0": eop.Y0, "Z0": eop.Z0,
            **{f"{a}_deg": math.degrees(getattr(eop, f"{a}_rad")) for a in _ANGLES}}


def camera_values(iop: Iop, eop: Eop) -> dict:
    """{key: value} for an (Iop, Eop) pair, in PARAMS order."""
    return {**iop_values(iop), **eop_values(eop)}


def dist_values(dist) -> dict:
    """{k1, k2, p1, p2, k3} of a Distortion (zeros for None)."""
    a = [0.0] * 5 if dist is None else dist.as_array()[:5].tolist()
    return dict(zip(DIST_KEYS, (float(v) for v in a)))


def std_values(std: dict) -> dict:
    """A refinement's standard deviations (core's names, radians) under PARAMS keys."""
    return {KEY_OF[n]: (math.degrees(s) if n.endswith("_rad") else s) for n, s in std.items() if n in KEY_OF}


def iop_from_values(v: dict) -> Iop:
    return Iop(v["xp_mm"], v["yp_mm"], v["cx_mm"], v["cy_mm"], v["alpha_rad"])


def eop_from_values(v: dict) -> Eop:
    return Eop.from_degrees(v["X0"], v["Y0"], v["Z0"], v["omega_deg"], v["phi_deg"], v["kappa_deg"])
