"""Edge validation shared by core's public functions."""

import numpy as np
from numpy.typing import ArrayLike

from .errors import InputError


def as_points(a: ArrayLike, dim: int, name: str, min_count: int = 1) -> np.ndarray:
    """Return ``a`` as a float64 (..., N, dim) array or raise InputError quoting it."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim < 2 or arr.shape[-1] != dim:
        raise InputError(f"{name} must have shape (..., N, {dim}); got shape {arr.shape}")
    if arr.shape[-2] < min_count:
        raise InputError(f"{name} needs at least {min_count} points; got {arr.shape[-2]}")
    finite(arr, name)
    return arr


def finite(arr: np.ndarray, name: str) -> np.ndarray:
    if np.isfinite(np.sum(arr)):  # fast path; the sum overflows only for huge values
        return arr
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InputError(f"{name} contains NaN or inf (first at index {tuple(int(i) for i in idx)})")
    return arr

