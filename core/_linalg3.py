"""Explicit 3x3 algebra on stacked matrices (..., 3, 3): faster than numpy's LAPACK calls
for many small matrices (``benchmarks/core_throughput.py``)."""

import numpy as np

from .errors import DegenerateError


def det3(A: np.ndarray) -> np.ndarray:
    """Determinants of stacked 3x3 matrices (...,) by the rule of Sarrus (vectorised)."""
    return (A[..., 0, 0] * (A[..., 1, 1] * A[..., 2, 2] - A[..., 1, 2] * A[..., 2, 1])
            - A[..., 0, 1] * (A[..., 1, 0] * A[..., 2, 2] - A[..., 1, 2] * A[..., 2, 0])
            + A[..., 0, 2] * (A[..., 1, 0] * A[..., 2, 1] - A[..., 1, 1] * A[..., 2, 0]))


def inv3(A: np.ndarray, det: np.ndarray | None = None) -> np.ndarray:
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
