"""Summary statistics the scores share (pure)."""

import numpy as np


def spread(x) -> dict:
    """{min, median, p90, max} of finite values ``x`` (COLMAP's model_comparer prints these);
    None for each when there are none."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if not len(x):
        return {"min": None, "median": None, "p90": None, "max": None}
    return {"min": float(x.min()), "median": float(np.median(x)), "p90": float(np.percentile(x, 90)),
            "max": float(x.max())}


def errors(e) -> dict:
    """{rms_px, median_px, p95_px, max_px} of error lengths ``e`` (px); None without any."""
    e = np.asarray(e, float)
    if not len(e):
        return {"rms_px": None, "median_px": None, "p95_px": None, "max_px": None}
    return {"rms_px": float(np.sqrt(np.mean(e ** 2))), "median_px": float(np.median(e)),
            "p95_px": float(np.percentile(e, 95)), "max_px": float(e.max())}


def rms(e):
    e = np.asarray(e, float)
    return float(np.sqrt(np.mean(e ** 2))) if len(e) else None
