"""IOP and EOP from the DLT: every method of the slides, each its own function.

All functions take L1..L11 as (..., 11) (L12 = 1) and return a ``Decomposition`` whose
fields carry the same leading axes. K is the slides' calibration matrix
[[-cx, -alpha cx, xp], [0, -cy, yp], [0, 0, 1]] (cx, cy > 0), R the image-to-ground
rotation with det +1, X0 the perspective centre. Every method returns a proper rotation;
a DLT for which none exists (a mirrored camera) raises ReflectionError.

Approach 1, closed form (slides "DLT -> IOP & EOP, Approach #1"):
    X0 = -D^-1 [L4, L8, 1]^T                                  (no sign ambiguity)
    lambda^2 = L9^2 + L10^2 + L11^2                            ((D D^T)_33)
    xp = (L1 L9 + L2 L10 + L3 L11) / lambda^2                  ((D D^T)_31)
    yp = (L5 L9 + L6 L10 + L7 L11) / lambda^2                  ((D D^T)_32)
    cy = [(L5^2 + L6^2 + L7^2) / lambda^2 - yp^2]^0.5          ((D D^T)_22)
    alpha cx = [(L1 L5 + L2 L6 + L3 L7) / lambda^2 - xp yp] / cy   ((D D^T)_12)
    cx = [(L1^2 + L2^2 + L3^2) / lambda^2 - (alpha cx)^2 - xp^2]^0.5   ((D D^T)_11)
    R = lambda D^-1 K,  sin phi = r13 = L9 / lambda, tan omega = -L10 / L11, ...
  (The slide for cy prints the radicand as (L5^2+L6^2+L7^2) / ((L9^2+L10^2+L11^2) - yp^2);
  the (D D^T)_22 relation it comes from gives the form above, which is what reproduces
  the printed tables.)

The sign of lambda. D D^T fixes only lambda^2. Rules (``sign_rule``):
  "origin"  the slides': the ground origin is visible, so L12 = 1 = -lambda r3.X0 with
            r3.X0 < 0 gives lambda < 0.
  "depth"   without that assumption: for every control point the DLT denominator
            w = L9 X + L10 Y + L11 Z + 1 equals lambda r3.(X - X0), and r3.(X - X0) < 0 for
            a point in front of the camera, so sign(lambda) = -sign(w). Needs the points;
            mixed signs raise InputError.
  "det"     no points needed: det D = lambda^3 det K det R^T with det K = cx cy > 0 and
            det R = +1, so sign(lambda) = sign(det D). This is the rule that makes R proper.
  Default: "depth" when control points are given, else "det". Whichever rule is used,
  a result whose R is a reflection raises ReflectionError naming the rule.

Approach 2, matrix factorization (slides "Factorization #1 / #2"):
  #1, Cholesky of N = D D^T, is wrong: Cholesky gives a lower-triangular factor G with
      G G^T = N, but lambda K is upper triangular (``naive_cholesky_factor`` shows it).
  #2, lambda K = [CHO(N^-1)]^-1: with N^-1 = M^T M (M upper triangular, positive
      diagonal), N = M^-1 M^-T, so M^-1 is an upper-triangular factor of N, but only up
      to a diagonal sign matrix S (N = (M^-1 S)(M^-1 S)^T): the raw factor has a positive
      diagonal. The slides normalise it by its (3,3) element and use R = lambda D^-1 K with
      lambda > 0: K has +cx, +cy and R = R_true diag(1, 1, -1), det R = -1, a reflection
      (the printed "Factorization #2" rotation matrices). ``decompose_factorization``
      keeps that raw result in ``K_raw``/``R_raw`` and corrects it: lambda K = M^-1 S with
      S = sign(lambda) diag(-1, -1, 1), i.e. K = K_raw diag(-1, -1, 1), lambda by the sign
      rule, R = lambda D^-1 K.
RQ decomposition: D = U Q (U upper triangular, Q orthogonal), computed from numpy's QR of
  the row-reversed transpose; lambda K = U S and R^T = S Q with the S that gives K the
  slides' signs.
"""

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike

from ._linalg3 import det3, inv3
from ._validate import finite
from .dlt import dlt_matrix
from .errors import InputError, ReflectionError
from .params import Eop, Iop
from .rotation import opk_from_rotation

SIGN_RULES = ("origin", "depth", "det")
METHODS = ("closed_form", "factorization", "rq")


@dataclass
class Decomposition:
    method: str
    sign_rule: str
    lam: np.ndarray        # (...,) the DLT's scale lambda (L12 = 1)
    K: np.ndarray          # (..., 3, 3) slides' calibration matrix
    R: np.ndarray          # (..., 3, 3) image to ground, det +1
    X0: np.ndarray         # (..., 3) perspective centre, ground units
    K_raw: np.ndarray | None = None   # factorization only: the slides' printed K (positive diagonal)
    R_raw: np.ndarray | None = None   # factorization only: the slides' printed R (det -1)

    @property
    def xp(self) -> np.ndarray:
        return self.K[..., 0, 2]

    @property
    def yp(self) -> np.ndarray:
        return self.K[..., 1, 2]

    @property
    def cx(self) -> np.ndarray:
        return -self.K[..., 0, 0]

    @property
    def cy(self) -> np.ndarray:
        return -self.K[..., 1, 1]

    @property
    def alpha(self) -> np.ndarray:
        return -self.K[..., 0, 1] / self.cx

    def angles_rad(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(omega, phi, kappa) in radians."""
        return opk_from_rotation(self.R)

    def iop(self) -> Iop:
        return Iop(float(self.xp), float(self.yp), float(self.cx), float(self.cy), float(self.alpha))

    def eop(self) -> Eop:
        w, p, k = self.angles_rad()
        return Eop(*(float(v) for v in self.X0), float(w), float(p), float(k))


def _split(L):
    P = dlt_matrix(L)
    D = P[..., :, :3]
    return P, D


def perspective_centre(L: ArrayLike) -> np.ndarray:
    """X0 = -D^-1 [L4, L8, L12]^T, (..., 3)."""
    P, D = _split(L)
    return _centre(P, _inv_checked(D))


def _centre(P, Dinv):
    return -(Dinv @ P[..., :, 3:])[..., 0]


def _inv_checked(D):
    det = det3(D)
    scale = np.abs(D).max(axis=(-1, -2)) ** 3
    if np.any(np.abs(det) <= 1e-14 * scale):
        raise InputError("D = [[L1 L2 L3] [L5 L6 L7] [L9 L10 L11]] is singular: not a camera")
    return inv3(D, det)


def lambda_sign(L: ArrayLike, sign_rule: str | None = None, XYZ: ArrayLike | None = None,
                P: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """sign(lambda) (...,) by the chosen rule (module docstring). Returns (sign, rule)."""
    P, D = _split(L) if P is None else (P, P[..., :, :3])
    if sign_rule is None:
        sign_rule = "depth" if XYZ is not None else "det"
    if sign_rule not in SIGN_RULES:
        raise InputError(f"unknown sign rule {sign_rule!r}; choose one of {SIGN_RULES}")
    if sign_rule == "origin":
        return -np.ones(D.shape[:-2]), sign_rule
    if sign_rule == "det":
        return np.sign(det3(D)), sign_rule
    if XYZ is None:
        raise InputError("the 'depth' sign rule needs the control points")
    XYZ = finite(np.asarray(XYZ, dtype=float), "control points")
    w = (XYZ @ P[..., 2, :3, None])[..., 0] + P[..., None, 2, 3]
    pos, neg = (w > 0).all(axis=-1), (w < 0).all(axis=-1)
    if not np.all(pos | neg):
        raise InputError("control points lie on both sides of the camera's principal plane "
                         "(DLT denominators of both signs): no camera sees them all")
    return np.where(pos, -1.0, 1.0), sign_rule


def _finish(method, rule, lam, K, Dinv, X0, **raw):
    R = lam[..., None, None] * (Dinv @ K)
    _check_proper(method, rule, det3(R))
    return Decomposition(method, rule, lam, K, R, X0, **raw)


def _sqrt_checked(v, what):
    if np.any(~(v > 0)):
        raise InputError(f"this DLT is not a camera: {what} = {float(np.min(v)):.6g} is not > 0")
    return np.sqrt(v)


def decompose_closed_form(L: ArrayLike, sign_rule: str | None = None, XYZ: ArrayLike | None = None) -> Decomposition:
    """Approach 1 of the slides (module docstring). Computed camera-last (every quantity
    an (M,) vector), which is what makes large batches fast; any leading shape works."""
    L = np.asarray(L, dtype=float)
    P = dlt_matrix(L)
    shape = L.shape[:-1]
    v = L.reshape(-1, 11).T                               # (11, M): L1..L11
    (d00, d01, d02, l4, d10, d11, d12, l8, d20, d21, d22) = v
    co00, co01, co02 = d11 * d22 - d12 * d21, d12 * d20 - d10 * d22, d10 * d21 - d11 * d20
    det = d00 * co00 + d01 * co01 + d02 * co02
    scale = np.abs(v[[0, 1, 2, 4, 5, 6, 8, 9, 10]]).max(axis=0) ** 3
    if np.any(np.abs(det) <= 1e-14 * scale):
        raise InputError("D = [[L1 L2 L3] [L5 L6 L7] [L9 L10 L11]] is singular: not a camera")
    r = 1.0 / det
    Di = [[co00 * r, (d02 * d21 - d01 * d22) * r, (d01 * d12 - d02 * d11) * r],
          [co01 * r, (d00 * d22 - d02 * d20) * r, (d02 * d10 - d00 * d12) * r],
          [co02 * r, (d01 * d20 - d00 * d21) * r, (d00 * d11 - d01 * d10) * r]]
    X0 = [-(Di[i][0] * l4 + Di[i][1] * l8 + Di[i][2]) for i in range(3)]   # -D^-1 [L4, L8, 1]
    lam2 = d20 * d20 + d21 * d21 + d22 * d22
    xp = (d00 * d20 + d01 * d21 + d02 * d22) / lam2
    yp = (d10 * d20 + d11 * d21 + d12 * d22) / lam2
    cy = _sqrt_checked((d10 * d10 + d11 * d11 + d12 * d12) / lam2 - yp ** 2, "(L5^2+L6^2+L7^2)/lambda^2 - yp^2")
    acx = ((d00 * d10 + d01 * d11 + d02 * d12) / lam2 - xp * yp) / cy
    cx = _sqrt_checked((d00 * d00 + d01 * d01 + d02 * d02) / lam2 - acx ** 2 - xp ** 2,
                       "(L1^2+L2^2+L3^2)/lambda^2 - (alpha cx)^2 - xp^2")
    sign, rule = lambda_sign(L, sign_rule, XYZ, P)
    lam = np.asarray(sign, dtype=float).reshape(-1) * np.sqrt(lam2)
    # R = lambda D^-1 K with K = [[-cx, -acx, xp], [0, -cy, yp], [0, 0, 1]]
    R = np.empty((3, 3) + lam.shape)
    for i in range(3):
        R[i, 0] = -lam * Di[i][0] * cx
        R[i, 1] = -lam * (Di[i][0] * acx + Di[i][1] * cy)
        R[i, 2] = lam * (Di[i][0] * xp + Di[i][1] * yp + Di[i][2])
    detR = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
            + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    _check_proper("closed_form", rule, detR)
    K = np.zeros((3, 3) + lam.shape)
    K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2], K[2, 2] = -cx, -acx, xp, -cy, yp, 1.0

    def stacked(A):  # (3, 3, M) -> shape + (3, 3)
        return np.moveaxis(A, -1, 0).reshape(shape + (3, 3))

    return Decomposition("closed_form", rule, lam.reshape(shape), stacked(K), stacked(R),
                         np.array(X0).T.reshape(shape + (3,)))


def _check_proper(method, rule, det):
    if np.any(det < 0):
        hint = (" (the 'origin' rule assumes the ground origin is in front of the camera)"
                if rule == "origin" else " (mirrored ground or image axes?)")
        raise ReflectionError(f"{method} with sign rule '{rule}' gives a reflection, det R = "
                              f"{float(np.min(det)):.6f}: no proper rotation fits this DLT{hint}")


def naive_cholesky_factor(L: ArrayLike) -> np.ndarray:
    """The slides' Factorization #1, which is wrong: the lower-triangular Cholesky factor
    G of D D^T (G G^T = D D^T). lambda K is upper triangular, so G is not lambda K."""
    _, D = _split(L)
    return np.linalg.cholesky(D @ np.swapaxes(D, -1, -2))


def decompose_factorization(L: ArrayLike, sign_rule: str | None = None,
                            XYZ: ArrayLike | None = None) -> Decomposition:
    """Approach 2, Factorization #2: lambda K = [CHO((D D^T)^-1)]^-1, sign-corrected.

    ``K_raw`` and ``R_raw`` are the slides' uncorrected result (positive diagonal, lambda
    taken > 0, det R_raw = -1 for a real camera)."""
    P, D = _split(L)
    Dinv = _inv_checked(D)
    N = D @ np.swapaxes(D, -1, -2)
    M = np.swapaxes(np.linalg.cholesky(np.linalg.inv(N)), -1, -2)  # N^-1 = M^T M, M upper
    lamK_raw = inv3(M)
    lam_raw = lamK_raw[..., 2, 2]
    K_raw = lamK_raw / lam_raw[..., None, None]
    R_raw = lam_raw[..., None, None] * (Dinv @ K_raw)
    K = K_raw * np.array([-1.0, -1.0, 1.0])  # K_raw diag(-1, -1, 1)
    sign, rule = lambda_sign(L, sign_rule, XYZ, P)
    return _finish("factorization", rule, sign * lam_raw, K, Dinv, _centre(P, Dinv),
                   K_raw=K_raw, R_raw=R_raw)


def rq3(A: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """RQ decomposition of stacked 3x3 matrices: A = U Q, U upper triangular, Q orthogonal."""
    Pm = np.eye(3)[::-1]
    Q1, R1 = np.linalg.qr(np.swapaxes(Pm @ A, -1, -2))
    U = Pm @ np.swapaxes(R1, -1, -2) @ Pm
    Q = Pm @ np.swapaxes(Q1, -1, -2)
    return U, Q


def decompose_rq(L: ArrayLike, sign_rule: str | None = None, XYZ: ArrayLike | None = None) -> Decomposition:
    """D = lambda K R^T by RQ decomposition, signs fixed to the slides' K convention."""
    P, D = _split(L)
    Dinv = _inv_checked(D)
    U, Q = rq3(D)
    sign, rule = lambda_sign(L, sign_rule, XYZ, P)
    dU = np.sign(np.diagonal(U, axis1=-2, axis2=-1))
    S = np.stack([-sign * dU[..., 0], -sign * dU[..., 1], sign * dU[..., 2]], axis=-1)
    lamK = U * S[..., None, :]
    lam = lamK[..., 2, 2]
    K = lamK / lam[..., None, None]
    return _finish("rq", rule, lam, K, Dinv, _centre(P, Dinv))


_BY_NAME = {"closed_form": decompose_closed_form, "factorization": decompose_factorization,
            "rq": decompose_rq}


BATCH_CHUNK = 16384  # cameras per chunk when a large batch is split over threads


def decompose(L: ArrayLike, method: str = "closed_form", sign_rule: str | None = None,
              XYZ: ArrayLike | None = None, threads: int | None = None) -> Decomposition:
    """Dispatch to one of METHODS. A batch (M, 11) larger than two chunks is decomposed
    in cache-sized chunks on ``threads`` threads (default one per CPU); numpy releases
    the GIL, and the results are the same as in one piece."""
    if method not in _BY_NAME:
        raise InputError(f"unknown decomposition method {method!r}; choose one of {METHODS}")
    fn = _BY_NAME[method]
    L = np.asarray(L, dtype=float)
    if L.ndim != 2 or len(L) <= 2 * BATCH_CHUNK:
        return fn(L, sign_rule=sign_rule, XYZ=XYZ)
    if threads is None:
        threads = os.cpu_count() or 1
    starts = range(0, len(L), BATCH_CHUNK)

    def part(s):
        pts = None if XYZ is None else np.asarray(XYZ)[s:s + BATCH_CHUNK]
        return fn(L[s:s + BATCH_CHUNK], sign_rule=sign_rule, XYZ=pts)

    if threads <= 1:
        parts = [part(s) for s in starts]
    else:
        with ThreadPoolExecutor(threads) as pool:
            parts = list(pool.map(part, starts))
    first = parts[0]
    join = {f.name: (None if getattr(first, f.name) is None else np.concatenate([getattr(p, f.name) for p in parts]))
            for f in fields(Decomposition) if f.name not in ("method", "sign_rule")}
    return Decomposition(first.method, first.sign_rule, **join)
