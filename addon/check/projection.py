"""The recovered camera judged where it is used: its true projection error over the whole
frame beside its predicted uncertainty (pure; no Blender).

Only a synthetic check can do this: it knows the camera that rendered the image. For every
pixel of a grid over the frame (at least GRID_MIN columns by rows, pixel centres from the
first to the last), take the pixel's ray through the *true* camera (Blender's, its lens
included), the point on it at ``depth`` along the true optical axis, and project that
point through the *recovered* camera: the distance to the pixel is the true error there.
The predicted sigma of the same point is the recovered camera's projection uncertainty,
propagated from the refinement's covariance (``core.uncertainty``): sqrt(trace Cov), px.
The used targets get both too, at their own points. The *covered* region is the convex
hull of the used targets' true images: inside it the camera was observed.

``depth`` defaults to the used targets' median distance along the true optical axis.
"""

from dataclasses import dataclass

import numpy as np

from ..core.collinearity import image_to_ground_ray
from ..core.frames import pixel_to_comparator, project_to_pixels
from ..core.uncertainty import projection_covariance
from ..detect.occlusion import hull

GRID_MIN = (32, 24)       # columns, rows at the least; more along the longer side
SIGMA_FACTOR = 3.0        # within_3sigma_fraction: the share of grid pixels within this many sigmas
MIN_WITHIN_FRACTION = 0.9  # the pass rule: an honest sigma covers at least this share ...
# ... and the camera is right where it was observed: inside the covered region every point off
# by at most this many detection RMS, or as many of its own predicted sigmas where those are
# larger (a field with little redundancy: seed-exp2's 8 targets for 11 parameters leave the
# camera 0.022 px off between them, 4.8 RMS but 1.3 of its predicted 0.016 px sigma)
COVERED_RMS_FACTOR = 3.0


@dataclass
class ProjectionMap:
    """The grid and the targets with their true errors and predicted sigmas (px)."""

    width_px: int
    height_px: int
    depth: float                  # ground units, along the true optical axis
    u_px: np.ndarray              # (nx,) the grid's columns
    v_px: np.ndarray              # (ny,) its rows
    true_error_px: np.ndarray     # (ny, nx)
    predicted_sigma_px: np.ndarray  # (ny, nx)
    inside: np.ndarray            # (ny, nx) bool: the grid pixel lies in the covered region
    targets_px: np.ndarray        # (K, 2) the used targets' true images
    target_error_px: np.ndarray   # (K,)
    target_sigma_px: np.ndarray   # (K,)
    hull_px: np.ndarray           # (H, 2) the covered region's outline

    def covered(self):
        """(true errors, predicted sigmas) px of the covered grid pixels and the used targets."""
        return (np.concatenate([self.true_error_px[self.inside], self.target_error_px]),
                np.concatenate([self.predicted_sigma_px[self.inside], self.target_sigma_px]))

    def summary(self) -> dict:
        """The report's ``projection`` block."""
        covered_err, covered_sig = self.covered()
        within = self.true_error_px <= SIGMA_FACTOR * self.predicted_sigma_px
        return {"depth": float(self.depth), "grid": [len(self.u_px), len(self.v_px)],
                "true_error_px": {"max_frame": float(self.true_error_px.max()),
                                  "rms_frame": float(np.sqrt(np.mean(self.true_error_px ** 2))),
                                  "max_covered": float(covered_err.max())},
                "predicted_sigma_px": {"max_frame": float(self.predicted_sigma_px.max()),
                                       "max_covered": float(covered_sig.max())},
                "within_3sigma_fraction": float(within.mean())}


def grid_size(width_px, height_px):
    """(nx, ny): at least GRID_MIN, the cells about square."""
    nx, ny = GRID_MIN
    return max(nx, int(round(ny * width_px / height_px))), max(ny, int(round(nx * height_px / width_px)))


def inside_convex(P, pts):
    """(M,) whether points (M, 2) lie inside or on the convex polygon P (counter-clockwise)."""
    if len(P) < 3:
        return np.zeros(len(pts), bool)
    e = np.roll(P, -1, axis=0) - P
    rel = pts[:, None, :] - P[None]
    cross = e[None, :, 0] * rel[..., 1] - e[None, :, 1] * rel[..., 0]
    return (cross >= -1e-9).all(axis=1)


def frame_grid(width_px, height_px):
    """(u (nx,), v (ny,), uv (ny * nx, 2)): the grid's columns, rows and pixels, row by
    row, from the first pixel centre to the last (``grid_size``)."""
    nx, ny = grid_size(width_px, height_px)
    u, v = np.linspace(0.0, width_px - 1.0, nx), np.linspace(0.0, height_px - 1.0, ny)
    uu, vv = np.meshgrid(u, v)
    return u, v, np.column_stack([uu.ravel(), vv.ravel()])


def true_offset(uv, width_px, height_px, pitch_mm, truth, other, depth):
    """((M, 2) px, (M, 3)): each pixel ``uv`` (M, 2)'s ray through the ``truth`` camera,
    the point on it at ``depth`` along the true optical axis, and that point's image through
    the ``other`` camera minus the pixel. Cameras are (Iop, Eop, Distortion or None). NaN
    where the other camera cannot image the point (behind it, or beyond its lens's fold)."""
    t_iop, t_eop, t_dist = truth
    axis = -t_eop.R_image_to_ground[:, 2]                  # the true camera's viewing direction
    origin, d = image_to_ground_ray(pixel_to_comparator(uv, width_px, height_px, pitch_mm), t_iop, t_eop, t_dist)
    P = origin + (depth / (d @ axis))[:, None] * d
    return project_to_pixels(P, other[0], other[1], width_px, height_px, pitch_mm, other[2]).uv - uv, P


def true_error(uv, width_px, height_px, pitch_mm, truth, other, depth):
    """(errors (M,) px, points (M, 3)): the length of ``true_offset``. The one rule of "the
    true error at a pixel": the check's map (``projection_map``) and ``dltlab score
    --calibration`` use it. A point the other camera cannot image is off by more than
    anything: infinite, never a silent NaN."""
    off, P = true_offset(uv, width_px, height_px, pitch_mm, truth, other, depth)
    err = np.linalg.norm(off, axis=1)
    return np.where(np.isfinite(err), err, np.inf), P


def projection_map(sc, ref, truth_iop, truth_eop, truth_dist, X_used, depth=None) -> ProjectionMap:
    """The map of the refined camera ``ref`` (a ``core.resection.Resection``) against the
    truth (module docstring); ``X_used`` (K, 3) the used targets' ground points."""
    W, H, pitch = sc.width_px, sc.height_px, sc.pitch_mm
    axis = -truth_eop.R_image_to_ground[:, 2]
    if depth is None:
        depth = float(np.median((X_used - truth_eop.centre) @ axis))
    u, v, uv = frame_grid(W, H)
    nx, ny = len(u), len(v)
    err, P = true_error(uv, W, H, pitch, (truth_iop, truth_eop, truth_dist), (ref.iop, ref.eop, ref.dist), depth)
    sig = np.sqrt(np.trace(projection_covariance(ref, P), axis1=1, axis2=2)) / pitch
    t_true = project_to_pixels(X_used, truth_iop, truth_eop, W, H, pitch, truth_dist).uv
    t_rec = project_to_pixels(X_used, ref.iop, ref.eop, W, H, pitch, ref.dist).uv
    t_sig = np.sqrt(np.trace(projection_covariance(ref, X_used), axis1=1, axis2=2)) / pitch
    outline = hull(t_true)
    return ProjectionMap(W, H, float(depth), u, v, err.reshape(ny, nx), sig.reshape(ny, nx),
                         inside_convex(outline, uv).reshape(ny, nx), t_true,
                         np.linalg.norm(t_rec - t_true, axis=1), t_sig, outline)


def text(block) -> str:
    """The report's one line on the projection block."""
    e, s = block["true_error_px"], block["predicted_sigma_px"]
    return (f"over the frame the recovered camera is off by at most {e['max_frame']:.3f} px (predicted σ up to "
            f"{s['max_frame']:.3f} px); inside the targets' hull at most {e['max_covered']:.3f} px")


def failures(pm: ProjectionMap, detection_rms_px) -> list:
    """The pass rule's two projection tests (module constants): one line per failure."""
    block = pm.summary()
    out = []
    if block["within_3sigma_fraction"] < MIN_WITHIN_FRACTION:
        out.append(f"projection: only {block['within_3sigma_fraction']:.3f} of the frame's grid within "
                   f"{SIGMA_FACTOR:g} predicted sigmas (< {MIN_WITHIN_FRACTION})")
    err, sig = pm.covered()
    allowed = COVERED_RMS_FACTOR * np.maximum(detection_rms_px, sig)
    if (err > allowed).any():
        k = int(np.argmax(err / allowed))
        out.append(f"projection: inside the targets' hull off by {err[k]:.4f} px > {COVERED_RMS_FACTOR:g} x "
                   f"max(the detection RMS {detection_rms_px:.4f} px, its predicted sigma {sig[k]:.4f} px)")
    return out
