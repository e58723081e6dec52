"""A pure test model for ``dltlab.detect.correspondence``: a 2-D world, no camera.

The targets' true image positions are known (``truth``, px). Their "plan" is the
preimage of the truth under a homography ``H_true`` (plan -> image, mild perspective), so
that a plan-to-image homography fitted to correct matches predicts every target exactly.

* The approximate prediction is the truth moved by a known rough transform ``A`` (a
  rotation of a few degrees, a scale off by a few per cent and a shift of several grid
  spacings about the image centre, plus a small perspective term): the prediction of the
  homography ``A @ H_true``. Its per-target error bound is honest: BOUND_MARGIN times the
  displacement the perturbation causes at that target, plus BOUND_FLOOR_PX.
* A refit is a plan-to-image homography fitted to the matches (``cv2.findHomography``,
  method 0: least squares on all of them) with a median-based rejection: a match whose
  residual exceeds OUTLIER_SIGMAS x 1.4826 x the median residual, or OUTLIER_FLOOR_PX,
  whichever is larger, is rejected and the fit repeated. The bound afterwards is
  ERR_SIGMAS x the residual RMS + ERR_FLOOR_PX, the same for every target.
* ``radius_px`` and ``minor_px`` are the drawn discs' radius (the image of a disc here is a
  disc: both semi-axes are its radius).
"""

import cv2
import numpy as np
from detect_synthetic import apply_h, disc_image

from dltlab.detect.correspondence import Model, Prediction

BOUND_MARGIN = 1.5
BOUND_FLOOR_PX = 1.0
OUTLIER_SIGMAS = 4.0
OUTLIER_FLOOR_PX = 1.0
ERR_SIGMAS = 4.0
ERR_FLOOR_PX = 0.5
BLUR = 0.5                 # the pixel filter of every test image (px)


class PlanModel(Model):
    """Predictions of targets with plan coordinates ``plan`` (N, 2) (module docstring)."""

    min_matches = 4

    def __init__(self, plan, ids, approx_uv, err_px, radius_px):
        self.plan = np.asarray(plan, float)
        self.ids = list(ids)
        self.index = {pid: k for k, pid in enumerate(self.ids)}
        self.approx_uv = np.asarray(approx_uv, float)
        self.err0 = np.asarray(err_px, float)
        self.r = np.broadcast_to(np.asarray(radius_px, float), (len(self.ids),)).copy()
        self.calls = []          # the number of matches of every predict() call

    @classmethod
    def rough(cls, truth, ids, radius_px, H_true, A):
        """The model whose first prediction is the truth moved by the rough transform A."""
        plan = apply_h(np.linalg.inv(H_true), truth)
        approx = apply_h(A @ H_true, plan)
        err = BOUND_MARGIN * np.linalg.norm(approx - truth, axis=1) + BOUND_FLOOR_PX
        return cls(plan, ids, approx, err, radius_px)

    def predict(self, ids, uv):
        self.calls.append(len(ids))
        if len(ids) == 0:
            return Prediction(uv=self.approx_uv.copy(), err_px=self.err0.copy(), radius_px=self.r.copy(),
                              minor_px=self.r.copy(), source="the rough homography")
        k = np.array([self.index[i] for i in ids])
        uv = np.asarray(uv, float)
        keep = np.ones(len(k), bool)
        for _ in range(5):
            if keep.sum() < self.min_matches:
                return None
            H, _ = cv2.findHomography(self.plan[k][keep], uv[keep], 0)
            if H is None:
                return None
            res = np.linalg.norm(apply_h(H, self.plan[k]) - uv, axis=1)
            sigma = 1.4826 * float(np.median(res[keep]))
            bad = keep & (res > max(OUTLIER_SIGMAS * sigma, OUTLIER_FLOOR_PX))
            if not bad.any():
                break
            keep &= ~bad
        n = int(keep.sum())
        rms = float(np.sqrt((res[keep] ** 2).sum() / max(1, 2 * n - 8)))
        return Prediction(uv=apply_h(H, self.plan), err_px=np.full(len(self.plan), ERR_SIGMAS * rms + ERR_FLOOR_PX),
                          radius_px=self.r.copy(), minor_px=self.r.copy(),
                          outliers=tuple(i for i, b in zip(ids, keep) if not b),
                          source=f"the homography of {n} matches")


def target_ids(n):
    return [f"T{k:03d}" for k in range(n)]


def jittered_grid(rng, shape, n_range=(50, 200), margin=40.0, jitter=0.12, min_spacing=40.0):
    """Target pixels on a jittered grid inside ``shape`` (H, W), ``margin`` px from the
    frame: nx x ny in n_range, each point moved by up to ``jitter`` x the spacing.
    Returns (points (N, 2), spacing)."""
    H, W = shape
    while True:
        nx = int(rng.integers(6, 18))
        ny = int(rng.integers(5, 14))
        if not n_range[0] <= nx * ny <= n_range[1]:
            continue
        spacing = min((W - 2 * margin) / (nx - 1), (H - 2 * margin) / (ny - 1))
        if spacing >= min_spacing:
            break
    gx, gy = np.meshgrid(np.arange(nx), np.arange(ny))
    pts = np.column_stack([gx.ravel(), gy.ravel()]) * spacing
    pts += (np.array([W, H]) - pts.max(axis=0)) / 2            # centred in the frame
    return pts + rng.uniform(-jitter, jitter, pts.shape) * spacing, spacing


def plan_homography(rng, shape):
    """A plan -> image homography with mild perspective (the plan is the image's preimage)."""
    H, W = shape
    img = np.array([[0, 0], [W, 0], [W, H], [0, H]], float)
    plan = img * 0.8 + rng.uniform(-0.05, 0.05, (4, 2)) * np.array([W, H])
    return cv2.getPerspectiveTransform(plan.astype(np.float32), img.astype(np.float32)).astype(np.float64)


def rough_transform(rng, centre, spacing, shift=(2.0, 3.0), rot_deg=3.0, scale=0.02, persp=1e-5):
    """A rough camera's error as an image homography about ``centre``: a rotation of
    +-rot_deg, a scale 1 +- scale, a shift of ``shift`` x spacing in a random direction, a
    perspective term of +-persp per px."""
    th = np.radians(rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.0) * rot_deg)
    s = 1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.0) * scale
    a = rng.uniform(-np.pi, np.pi)
    M = np.eye(3)
    M[:2, :2] = s * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    M[:2, 2] = rng.uniform(*shift) * spacing * np.array([np.cos(a), np.sin(a)])
    M[2, :2] = rng.uniform(-persp, persp, 2)
    T = np.eye(3)
    T[:2, 2] = centre
    return T @ M @ np.linalg.inv(T)


def render(shape, discs, blur=BLUR):
    """The image of discs [(cx, cy, r), ...] (area-exact, then the pixel filter); a disc
    wholly outside the frame draws nothing."""
    H, W = shape
    inside = [(x, y, r) for x, y, r in discs if -0.5 - r < x < W - 0.5 + r and -0.5 - r < y < H - 0.5 + r]
    return disc_image(shape, inside, blur=blur)


def matched_errors(det, ids, truth):
    """|matched uv - the true centre of the same id| (px), one per match."""
    index = {pid: k for k, pid in enumerate(ids)}
    if not det.ids:
        return np.zeros(0)
    return np.linalg.norm(det.uv - truth[[index[i] for i in det.ids]], axis=1)


def assert_partition(det, ids):
    """Every id is matched, missing, ambiguous, duplicated or excluded, exactly one of
    these, and an id that is not matched has no pixel."""
    groups = [list(det.ids), list(det.missing), list(det.ambiguous), list(det.duplicated), list(det.excluded)]
    flat = [i for g in groups for i in g]
    assert sorted(flat) == sorted(ids), groups
    assert det.uv.shape == (len(det.ids), 2)
    assert list(det.ids) == [i for i in ids if i in det.ids]       # the scene's order
