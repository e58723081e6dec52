"""The 11-parameter Direct Linear Transformation: forward model and estimation.

Slides "Collinearity Equations -> DLT":
    [x, y, 1]^T ~ P [X, Y, Z, 1]^T,   P = [[L1, L2, L3, L4], [L5, L6, L7, L8], [L9, L10, L11, 1]]
    D = P[:, :3] = lambda K R^T,   [L4, L8, L12]^T = -lambda K R^T X0
so  x = (L1 X + L2 Y + L3 Z + L4) / (L9 X + L10 Y + L11 Z + 1)
    y = (L5 X + L6 Y + L7 Z + L8) / (L9 X + L10 Y + L11 Z + 1).

Estimation from N >= 6 control points, three estimators (all exact on exact data):
  "l12"        the slides' linear least squares with L12 = 1 in the given coordinates:
               L1 X + L2 Y + L3 Z + L4 - x L9 X - x L10 Y - x L11 Z = x (and y alike).
  "normalized" Hartley conditioning (centroids to 0, mean distance sqrt(3) / sqrt(2)),
               then the L12 = 1 least squares in the conditioned frame, whose origin (the
               control centroid) is visible, so the slides' assumption holds there by
               construction; de-conditioned and rescaled to L12 = 1.
  "hartley"    Hartley's normalised homogeneous DLT: min |A p| with |p| = 1 by SVD in
               the conditioned frame (Hartley & Zisserman, Multiple View Geometry, 2nd
               ed., alg. 7.1), de-conditioned and rescaled to L12 = 1.

Statistics (all estimators): residuals are image residuals, observed minus reprojected
(N, 2); sigma0^2 = sum r^2 / (2N - 11); the covariance of L1..L11 is
sigma0^2 (J^T J)^-1 with J the Jacobian of the reprojection with respect to L (first
order; exact for the estimator that minimises image residuals). The condition number is
that of J in Hartley's conditioned frame (isotropic scaling, so it is independent of
units and origins but, unlike column scaling, still sees a flat or thin control field).

Refused with InputError/DegenerateError: fewer than 6 points, NaN or inf, duplicate ids,
collinear or coplanar control (the 11-parameter DLT is singular there), a camera whose
L12 would be 0. A NearDegenerateWarning (with the condition number) when cond > COND_WARN.
"""

import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ._validate import as_points, finite
from .errors import DegenerateError, InputError
from .params import Eop, Iop

MIN_POINTS = 6
PLANARITY_TOL = 1e-9  # smallest / largest singular value of the centred control points
COND_WARN = 1e5       # conditioned-frame condition number above which we warn
METHODS = ("l12", "normalized", "hartley")


class NearDegenerateWarning(UserWarning):
    """The control configuration determines the DLT only weakly."""


@dataclass
class DltEstimate:
    L: np.ndarray                 # (11,) L1..L11 with L12 = 1
    method: str
    residuals: np.ndarray         # (N, 2) observed - reprojected, image units
    sigma0: float                 # image units
    cov: np.ndarray               # (11, 11)
    condition_number: float
    warnings: list = field(default_factory=list)

    @property
    def P(self):
        return dlt_matrix(self.L)

    @property
    def std(self):
        return np.sqrt(np.diag(self.cov))


def dlt_matrix(L):
    """(..., 11) L1..L11 to the (..., 3, 4) projection matrix with L12 = 1."""
    L = np.asarray(L, dtype=float)
    if L.shape[-1] != 11:
        raise InputError(f"a DLT needs 11 parameters L1..L11; got shape {L.shape}")
    finite(L, "DLT parameters")
    return np.concatenate([L, np.ones(L.shape[:-1] + (1,))], axis=-1).reshape(L.shape[:-1] + (3, 4))


def dlt_from_matrix(P):
    """(..., 3, 4) projection matrix (any scale) to L1..L11 (..., 11) with L12 = 1."""
    P = np.asarray(P, dtype=float)
    p34 = P[..., 2, 3]
    scale = np.abs(P).max(axis=(-1, -2))
    if np.any(np.abs(p34) <= 1e-12 * scale):
        raise InputError("P[2, 3] is 0: the ground origin lies in the camera's principal plane, "
                         "so L12 = 1 cannot be imposed; translate the ground coordinates")
    return (P / p34[..., None, None]).reshape(P.shape[:-2] + (12,))[..., :11]


def dlt_from_kr(K, R_image_to_ground, X0):
    """L (..., 11) from K (..., 3, 3), R (..., 3, 3) and X0 (..., 3): P = K R^T [I | -X0]."""
    KRt = np.asarray(K) @ np.swapaxes(np.asarray(R_image_to_ground), -1, -2)
    P = np.concatenate([KRt, -(KRt @ np.asarray(X0)[..., None])], axis=-1)
    return dlt_from_matrix(P)


def dlt_from_orientation(iop: Iop, eop: Eop):
    """The slides' CE -> DLT: L1..L11 from IOP and EOP (L12 = 1)."""
    return dlt_from_kr(iop.K, eop.R_image_to_ground, eop.centre)


def dlt_project(L, XYZ):
    """Image coordinates (..., N, 2) of ground points (..., N, 3) under L (..., 11).

    Raises InputError where the denominator L9 X + L10 Y + L11 Z + 1 is 0."""
    P = dlt_matrix(L)
    XYZ = np.asarray(XYZ, dtype=float)
    h = XYZ @ np.swapaxes(P[..., :, :3], -1, -2) + P[..., None, :, 3]
    if np.any(h[..., 2] == 0):
        raise InputError("a point lies on the camera's principal plane (DLT denominator 0)")
    return h[..., :2] / h[..., 2:3]


def check_control(XYZ, xy, ids=None):
    """Validate control points (N, 3) and observations (N, 2); return float arrays.

    Raises InputError / DegenerateError naming the problem."""
    XYZ = as_points(XYZ, 3, "control points (X, Y, Z)")
    xy = as_points(xy, 2, "image observations (x, y)")
    if XYZ.ndim != 2 or xy.ndim != 2:
        raise InputError(f"expected (N, 3) and (N, 2); got {XYZ.shape} and {xy.shape}")
    if len(XYZ) != len(xy):
        raise InputError(f"{len(XYZ)} control points but {len(xy)} observations")
    if len(XYZ) < MIN_POINTS:
        raise InputError(f"the 11-parameter DLT needs at least {MIN_POINTS} control points; got {len(XYZ)}")
    if ids is not None:
        ids = list(ids)
        seen, dup = set(), []
        for i in ids:
            if i in seen:
                dup.append(i)
            seen.add(i)
        if dup:
            raise InputError(f"duplicate point id(s): {sorted(set(map(str, dup)))}")
    s = np.linalg.svd(XYZ - XYZ.mean(axis=0), compute_uv=False)
    if s[0] == 0 or s[1] <= PLANARITY_TOL * s[0]:
        raise DegenerateError("control points are collinear (or coincide): the 11-parameter DLT is singular")
    if s[2] <= PLANARITY_TOL * s[0]:
        raise DegenerateError(
            f"control points are coplanar (thickness/extent = {s[2] / s[0]:.2e}): "
            "the 11-parameter DLT is singular for a planar field")
    return XYZ, xy


def _conditioning(pts):
    """Hartley's similarity T (d+1, d+1) moving the centroid to 0, mean distance sqrt(d)."""
    d = pts.shape[-1]
    c = pts.mean(axis=-2)
    centred = pts - c[..., None, :]
    dist = np.sqrt((centred * centred).sum(axis=-1)).mean(axis=-1)
    s = np.sqrt(d) / dist
    T = np.zeros(pts.shape[:-2] + (d + 1, d + 1))
    for i in range(d):
        T[..., i, i] = s
    T[..., :d, d] = -s[..., None] * c
    T[..., d, d] = 1.0
    return T


def _apply(T, pts):
    d = pts.shape[-1]
    return pts @ np.swapaxes(T[..., :d, :d], -1, -2) + T[..., None, :d, d]


def _design_l12(XYZ, xy):
    """The slides' L12 = 1 observation equations: A (2N, 11), b (2N,)."""
    n = len(XYZ)
    A = np.zeros((2 * n, 11))
    A[0::2, 0:3] = XYZ
    A[0::2, 3] = 1
    A[1::2, 4:7] = XYZ
    A[1::2, 7] = 1
    A[0::2, 8:11] = -xy[:, :1] * XYZ
    A[1::2, 8:11] = -xy[:, 1:] * XYZ
    return A, xy.reshape(-1)


def _lstsq_scaled(A, b):
    """Least squares with unit-norm column scaling (the same solution, better conditioned)."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1
    sol = np.linalg.lstsq(A / scale, b, rcond=None)[0]
    return sol / scale


def _solve_l12(XYZ, xy):
    A, b = _design_l12(XYZ, xy)
    return _lstsq_scaled(A, b)


def _solve_normalized(XYZ, xy, homogeneous):
    U = _conditioning(XYZ)
    T = _conditioning(xy)
    Xn, xn = _apply(U, XYZ), _apply(T, xy)
    if homogeneous:
        A, b = _design_l12(Xn, xn)
        A = np.column_stack([A, -b])  # unknown L12 moved to the left: A [L; L12] = 0
        p = np.linalg.svd(A)[2][-1]
    else:
        p = np.append(_solve_l12(Xn, xn), 1.0)
    Pn = p.reshape(3, 4)
    return dlt_from_matrix(np.linalg.solve(T, Pn @ U))


def reprojection_jacobian(L, XYZ):
    """d(x, y)/dL1..L11 at the model's own projections: (2N, 11), rows x1, y1, x2, ..."""
    xy_hat = dlt_project(L, XYZ)
    w = XYZ @ np.asarray(L)[8:11] + 1.0
    A, _ = _design_l12(XYZ, xy_hat)
    return A / np.repeat(w, 2)[:, None]


def conditioned_condition_number(L, XYZ, xy):
    """cond of the reprojection Jacobian for the DLT expressed in Hartley's conditioned
    frame of these points (similarity-invariant; large for flat or thin control)."""
    U, T = _conditioning(XYZ), _conditioning(xy)
    Pn = T @ dlt_matrix(L) @ np.linalg.inv(U)
    Ln = dlt_from_matrix(Pn)
    s = np.linalg.svd(reprojection_jacobian(Ln, _apply(U, XYZ)), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def estimate_dlt(XYZ, xy, method="normalized", ids=None) -> DltEstimate:
    """Estimate L1..L11 from control points XYZ (N, 3) and image observations xy (N, 2).

    ``method`` is one of METHODS (module docstring). Ground and image units are the
    caller's; results are in those units.
    """
    if method not in METHODS:
        raise InputError(f"unknown DLT method {method!r}; choose one of {METHODS}")
    XYZ, xy = check_control(XYZ, xy, ids)
    if method == "l12":
        L = _solve_l12(XYZ, xy)
    else:
        L = _solve_normalized(XYZ, xy, homogeneous=(method == "hartley"))
    finite(L, "estimated DLT")
    residuals = xy - dlt_project(L, XYZ)
    dof = 2 * len(XYZ) - 11
    sigma0 = float(np.sqrt((residuals ** 2).sum() / dof)) if dof > 0 else 0.0
    J = reprojection_jacobian(L, XYZ)
    cond = conditioned_condition_number(L, XYZ, xy)
    notes = []
    if not np.isfinite(cond) or cond > COND_WARN:
        msg = f"control configuration is near-degenerate for the DLT (condition number {cond:.3g})"
        warnings.warn(msg, NearDegenerateWarning, stacklevel=2)
        notes.append(msg)
    scale = np.linalg.norm(J, axis=0)
    Jn = J / scale
    cov = sigma0 ** 2 * np.linalg.pinv(Jn.T @ Jn) / np.outer(scale, scale)
    return DltEstimate(L, method, residuals, sigma0, cov, cond, notes)


BATCH_CHUNK = 8192  # cameras per pass: keeps the working set in cache


def estimate_dlt_batch(XYZ, xy, threads=None):
    """Batched "normalized" estimate: XYZ (M, N, 3), xy (M, N, 2) -> L (M, 11).

    The same estimator as ``estimate_dlt(method="normalized")``, solved for all cameras
    at once: in the centred frame (see ``_centre_last``) the L12 = 1 normal equations
    have the block form
        [[S, 0, -Gx], [0, S, -Gy], [-Gx^T, -Gy^T, H]] [a; b; c] = [hx; hy; -g]
    with S = sum p p^T (p = (X, Y, Z, 1); block diagonal because the centroid is 0),
    Gx = sum x p q^T, Gy = sum y p q^T, H = sum (x^2 + y^2) q q^T, q = (X, Y, Z), so
    c = (L9, L10, L11) solves the 3x3 Schur complement and a, b follow. Every sum is a
    moment sum_n w_n f_n with w in (1, x, y, x^2 + y^2) and f in (1, q, q q^T): one
    stacked matrix product gives them all. Validation (finiteness, N >= 6, per-camera
    coplanarity) is batched too. Cameras are processed in chunks of BATCH_CHUNK on
    ``threads`` threads (default: one per CPU; 1 for a serial run).
    """
    XYZ = as_points(XYZ, 3, "control points (X, Y, Z)", MIN_POINTS)
    xy = as_points(xy, 2, "image observations (x, y)", MIN_POINTS)
    if XYZ.ndim != 3 or xy.shape[:-1] != XYZ.shape[:-1]:
        raise InputError(f"expected (M, N, 3) and (M, N, 2); got {XYZ.shape} and {xy.shape}")
    L = np.empty(XYZ.shape[:1] + (11,))

    def run(s):
        L[s:s + BATCH_CHUNK] = _estimate_chunk(XYZ[s:s + BATCH_CHUNK], xy[s:s + BATCH_CHUNK], s)

    starts = range(0, len(L), BATCH_CHUNK)
    if threads is None:
        threads = min(os.cpu_count() or 1, len(starts))
    if threads <= 1:
        for s in starts:
            run(s)
    else:
        # numpy releases the GIL in its loops, so chunks run in parallel on threads
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(run, starts))
    return finite(L, "estimated DLT")


def _centre_last(pts):
    """Camera-last centring: pts (M, n, d) -> (centred (d, n, M), centroid (M, d)).

    Only the centring defines the "normalized" estimator: the L12 = 1 least squares in a
    translated frame is invariant to isotropic scaling of either frame, and the adjugate
    solves below are scale-covariant, so the batch skips Hartley's scaling pass. The
    camera axis goes last so that every elementwise loop runs over cameras, not over the
    few points of one camera (5x faster here)."""
    t = np.ascontiguousarray(pts.transpose(2, 1, 0))
    c = t.mean(axis=1)
    return t - c[:, None, :], c.T


def _estimate_chunk(XYZ, xy, first):
    M, n = XYZ.shape[:2]
    q, cU = _centre_last(XYZ)                            # (3, n, M)
    m, cT = _centre_last(xy)                             # (2, n, M)
    W = np.empty((4, n, M))                              # weights 1, x, y, x^2 + y^2
    W[0], W[1], W[2] = 1.0, m[0], m[1]
    np.add(m[0] * m[0], m[1] * m[1], out=W[3])
    F = np.empty((10, n, M))                             # features 1, q, q q^T (6)
    F[0] = 1.0
    F[1:4] = q
    for k, (i, j) in enumerate(_PAIRS):
        np.multiply(q[i], q[j], out=F[4 + k])
    mom = np.einsum("anm,bnm->abm", W, F)               # (4, 10, M): sum_n w_a f_b

    # The 3x3 algebra, camera-last: each entry is an (M,) vector (nested lists).
    def sym(w):
        return [[mom[w, 4 + _SYM[i][j]] for j in range(3)] for i in range(3)]

    C, Gx, Gy, H = sym(0), sym(1), sym(2), sym(3)       # S = diag-block(C, n)
    hx, hy, g = mom[1, 1:4], mom[2, 1:4], mom[3, 1:4]   # hx = Gx's row of 1s
    hx1, hy1 = mom[1, 0], mom[2, 0]
    detC = (C[0][0] * (C[1][1] * C[2][2] - C[1][2] * C[2][1])
            - C[0][1] * (C[1][0] * C[2][2] - C[1][2] * C[2][0])
            + C[0][2] * (C[1][0] * C[2][1] - C[1][1] * C[2][0]))
    # det C / (tr C)^3 is a cheap flatness measure (0 for a plane, 1/27 for a ball); a
    # per-camera eigen-decomposition would cost more than the whole estimate.
    flat = detC / (C[0][0] + C[1][1] + C[2][2]) ** 3
    if np.any(flat <= PLANARITY_TOL ** 2):
        bad = first + np.flatnonzero(flat <= PLANARITY_TOL ** 2)
        raise DegenerateError(f"coplanar or collinear control in camera(s) {bad[:10].tolist()}")
    Ci, _ = _inv3_soa(C)
    CiGx, CiGy = _mm_soa(Ci, Gx), _mm_soa(Ci, Gy)
    GCG_x, GCG_y = _mm_soa(Gx, CiGx), _mm_soa(Gy, CiGy)
    Sch = [[H[i][j] - GCG_x[i][j] - GCG_y[i][j] - (hx[i] * hx[j] + hy[i] * hy[j]) / n for j in range(3)]
           for i in range(3)]
    rhs = [-g[i] + sum(CiGx[j][i] * hx[j] + CiGy[j][i] * hy[j] for j in range(3))
           + (hx[i] * hx1 + hy[i] * hy1) / n for i in range(3)]
    Si, _ = _inv3_soa(Sch)
    c = _mv_soa(Si, rhs)
    a_q = _mv_soa(Ci, [hx[i] + sum(Gx[i][j] * c[j] for j in range(3)) for i in range(3)])
    b_q = _mv_soa(Ci, [hy[i] + sum(Gy[i][j] * c[j] for j in range(3)) for i in range(3)])
    a_1 = (hx1 + sum(hx[j] * c[j] for j in range(3))) / n
    b_1 = (hy1 + sum(hy[j] * c[j] for j in range(3))) / n
    P = np.empty((3, 4, M))
    for r, (row3, r1) in enumerate(((a_q, a_1), (b_q, b_1), (c, 1.0))):
        for j in range(3):
            P[r, j] = row3[j]
        # undo the translations: P = T^-1 Pn U, U = [[I, -cU], [0, 1]], T^-1 = [[I, cT], [0, 1]]
        P[r, 3] = r1 - sum(row3[j] * cU[:, j] for j in range(3))
    P[:2] += cT.T[:, None, :] * P[2][None]
    flat = P.reshape(12, M)
    p34 = flat[11]
    if np.any(np.abs(p34) <= 1e-12 * np.abs(flat).max(axis=0)):
        raise InputError("P[2, 3] is 0 for a camera: the ground origin lies in its principal plane, "
                         "so L12 = 1 cannot be imposed; translate the ground coordinates")
    return (flat[:11] / p34).T


def _mm_soa(A, B):
    return [[A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j] for j in range(3)] for i in range(3)]


def _mv_soa(A, v):
    return [A[i][0] * v[0] + A[i][1] * v[1] + A[i][2] * v[2] for i in range(3)]


def _inv3_soa(A):
    """Inverse (nested lists of (M,) vectors) and determinant of camera-last 3x3 matrices."""
    (a, b, c), (d, e, f), (g, h, i) = A
    co00, co01, co02 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co00 + b * co01 + c * co02
    if np.any(det == 0):
        raise DegenerateError("singular 3x3 system")
    r = 1.0 / det
    return [[co00 * r, (c * h - b * i) * r, (b * f - c * e) * r],
            [co01 * r, (a * i - c * g) * r, (c * d - a * f) * r],
            [co02 * r, (b * g - a * h) * r, (a * e - b * d) * r]], det


_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
_SYM = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])


def _det3(A):
    """Determinants of stacked 3x3 matrices (...,) by the rule of Sarrus (vectorised)."""
    return (A[..., 0, 0] * (A[..., 1, 1] * A[..., 2, 2] - A[..., 1, 2] * A[..., 2, 1])
            - A[..., 0, 1] * (A[..., 1, 0] * A[..., 2, 2] - A[..., 1, 2] * A[..., 2, 0])
            + A[..., 0, 2] * (A[..., 1, 0] * A[..., 2, 1] - A[..., 1, 1] * A[..., 2, 0]))


def _inv3(A, det=None):
    """Inverse of stacked 3x3 matrices (..., 3, 3) by the adjugate (vectorised)."""
    a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 0], A[..., 1, 1], A[..., 1, 2]
    g, h, i = A[..., 2, 0], A[..., 2, 1], A[..., 2, 2]
    co00, co01, co02 = e * i - f * h, f * g - d * i, d * h - e * g
    if det is None:
        det = a * co00 + b * co01 + c * co02
    if np.any(det == 0):
        raise DegenerateError("singular 3x3 system")
    inv = np.empty_like(A)
    inv[..., 0, 0], inv[..., 1, 0], inv[..., 2, 0] = co00, co01, co02
    inv[..., 0, 1] = c * h - b * i
    inv[..., 0, 2] = b * f - c * e
    inv[..., 1, 1] = a * i - c * g
    inv[..., 1, 2] = c * d - a * f
    inv[..., 2, 1] = b * g - a * h
    inv[..., 2, 2] = a * e - b * d
    return inv / det[..., None, None]
