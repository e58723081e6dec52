"""The "normalized" DLT estimate for many cameras at once (``estimate_dlt_batch``)."""

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import ArrayLike

from .._validate import as_points, finite
from ..errors import DegenerateError, InputError
from .estimate import MIN_POINTS, PLANARITY_TOL

BATCH_CHUNK = 8192  # cameras per pass: keeps the working set in cache


def estimate_dlt_batch(XYZ: ArrayLike, xy: ArrayLike, threads: int | None = None) -> np.ndarray:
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
    few points of one camera (``benchmarks/core_throughput.py`` times the whole batch)."""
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
