"""The seed's two experiments recomputed from their printed inputs, and its analysis.

``reproduce_tables`` follows the slides: the DLT parameters come from projecting the
eight printed object points with each experiment's IOP/EOP and solving the L12 = 1 least
squares; every decomposition starts from the *printed* (rounded to 8 decimals) DLT
parameters, as the slides did, which is why the printed perspective centre of Exp. 1 is
999.99998323 and not 1000. Factorization #2 is shown raw (the slides' positive diagonal
and reflected R, det -1) and corrected (det +1).
"""

from dataclasses import dataclass

import numpy as np

from .. import analysis
from ..collinearity import ground_to_image
from ..decomposition import decompose_closed_form, decompose_factorization, decompose_rq
from ..dlt import dlt_from_orientation, dlt_matrix, estimate_dlt
from ..params import Eop, Iop
from ..resection import refine
from . import printed

EXPERIMENTS = ("exp1", "exp2")


@dataclass
class TableCheck:
    table: str
    experiment: str
    printed: np.ndarray | None    # None where the slides print nothing (our corrected result)
    computed: np.ndarray
    decimals: int
    note: str = ""

    @property
    def max_abs_diff(self) -> float | None:
        return None if self.printed is None else float(np.abs(self.computed - self.printed).max())

    @property
    def ok(self) -> bool:
        if self.printed is None:
            return True
        # half a unit in the last printed digit, plus float round-off of that digit
        tol = 0.5 * 10.0 ** -self.decimals * (1 + 1e-6)
        return self.max_abs_diff <= tol


def seed_camera(experiment: str) -> tuple[Iop, Eop]:
    """(Iop, Eop) of the seed's experiment 'exp1' or 'exp2' (mm, m, radians)."""
    i = printed.INPUTS[experiment]
    return (Iop(i["xp"], i["yp"], i["cx"], i["cy"], i["alpha"]),
            Eop.from_degrees(i["X0"], i["Y0"], i["Z0"], i["omega_deg"], i["phi_deg"], i["kappa_deg"]))


def seed_points() -> np.ndarray:
    return np.array(printed.POINTS, dtype=float)


def printed_dlt(experiment: str) -> np.ndarray:
    """L1..L11 as printed (rounded to 8 decimals)."""
    return np.array(printed.PRINTED["dlt"][experiment], dtype=float).reshape(-1)[:11]


def reproduce_tables() -> list[TableCheck]:
    """Every printed table of the seed, recomputed: a list of TableCheck."""
    out = []
    X = seed_points()
    for e in EXPERIMENTS:
        iop, eop = seed_camera(e)
        xy = ground_to_image(X, iop, eop)
        L_est = estimate_dlt(X, xy, method="l12").L
        pr = lambda name, e=e: np.array(printed.PRINTED[name][e], dtype=float)  # noqa: E731
        dec = lambda name: printed.PRINTED[name]["decimals"]  # noqa: E731
        out.append(TableCheck("dlt", e, pr("dlt"), dlt_matrix(L_est), dec("dlt"),
                              "least squares (L12 = 1) on the 8 projected object points"))
        L = printed_dlt(e)
        cf = decompose_closed_form(L, XYZ=X)
        fa = decompose_factorization(L, XYZ=X)
        rq = decompose_rq(L, XYZ=X)
        out.append(TableCheck("K_factorization1", e, pr("K_factorization1"), cf.K, dec("K_factorization1"),
                              "closed form (approach 1) from the printed DLT"))
        out.append(TableCheck("K_factorization2", e, pr("K_factorization2"), fa.K_raw, dec("K_factorization2"),
                              "[CHO((D D^T)^-1)]^-1 / its (3,3) element, raw as printed"))
        out.append(TableCheck("K_factorization2_corrected", e, None, fa.K, 8,
                              "raw K times diag(-1, -1, 1): the slides' sign convention"))
        out.append(TableCheck("K_rq", e, None, rq.K, 8, "RQ decomposition of D"))
        out.append(TableCheck("R_factorization1", e, pr("R_factorization1"), cf.R, dec("R_factorization1"),
                              f"lambda D^-1 K, det = {np.linalg.det(cf.R):+.8f}"))
        out.append(TableCheck("R_factorization2", e, pr("R_factorization2"), fa.R_raw, dec("R_factorization2"),
                              f"raw, with lambda > 0: det = {np.linalg.det(fa.R_raw):+.8f}, a reflection "
                              "(R_true diag(1, 1, -1))"))
        out.append(TableCheck("R_factorization2_corrected", e, None, fa.R, 8,
                              f"corrected (lambda by the '{fa.sign_rule}' rule): det = {np.linalg.det(fa.R):+.8f}"))
        out.append(TableCheck("R_rq", e, None, rq.R, 8, f"det = {np.linalg.det(rq.R):+.8f}"))
        out.append(TableCheck("RRt_factorization1", e, pr("RRt_factorization1"), cf.R @ cf.R.T,
                              dec("RRt_factorization1")))
        out.append(TableCheck("RRt_factorization2", e, pr("RRt_factorization2"), fa.R_raw @ fa.R_raw.T,
                              dec("RRt_factorization2"), "orthogonal, yet det -1"))
        out.append(TableCheck("perspective_centre", e, pr("perspective_centre"), cf.X0,
                              dec("perspective_centre"), "-D^-1 [L4, L8, 1] from the printed DLT"))
    return out


def seed_analysis(sigma_image_mm: float = 0.005) -> dict[str, dict]:
    """The final analysis for both experiments: a dict per experiment.

    Conditioning of D (plane normals, condition numbers), the correlations and predicted
    standard deviations of the 11 IOP/EOP under ``sigma_image_mm`` of image noise (from
    the collinearity refinement's cofactor matrix at the true camera), and the error the
    printed 8-decimal rounding of the DLT causes in the perspective centre.
    """
    X = seed_points()
    out = {}
    for e in EXPERIMENTS:
        iop, eop = seed_camera(e)
        L = dlt_from_orientation(iop, eop)
        xy = ground_to_image(X, iop, eop)
        res = refine(X, xy, iop, eop, sigma_image=sigma_image_mm)
        _, _, pairs = analysis.parameter_correlations(res)
        pc_err = decompose_closed_form(printed_dlt(e), XYZ=X).X0 - eop.centre
        out[e] = {
            "normal_angles_deg": {k: float(v) for k, v in analysis.normal_angles_deg(L).items()},
            "condition": {k: float(v) for k, v in analysis.condition_numbers(L).items()},
            "strongest_correlations": [{"a": a, "b": b, "r": r} for a, b, r in pairs[:5]],
            "sigma_image_mm": sigma_image_mm,
            "predicted_std": res.std,
            "rounding_pc_error_m": pc_err.tolist(),
            "rounding_pc_error_norm_m": float(np.linalg.norm(pc_err)),
        }
    return out
