"""Camera poses for synthetic datasets (pure: no bpy).

Every pose is a function of (seed, view index, attempt) alone, drawn from
numpy.random.default_rng([seed, view, attempt]), so a dataset is the same whatever the
number of workers, shards or resumes. Frames and units: ``dltlab.core`` (EOP in ground
units and radians, R image to ground).

  random  the declared camera's centre plus a uniform offset in a box (``box`` ground
          units per axis, default 20 % of the camera's distance to the field), looking at
          the targets' centroid plus a jitter (``jitter``, default 5 % of the field's
          extent), rolled by a uniform angle in +-``roll_deg`` about the viewing axis.
          With ``angle_deg`` set, no look-at: omega, phi and kappa are the declared ones
          plus uniform offsets in +-``angle_deg``.
  orbit   views evenly spaced in azimuth on the circle around the field's vertical axis
          through the declared camera (same height, same horizontal distance), looking
          at the centroid, with the declared roll.
  calibration  views planned to cover the frame for a calibration (``calibration_poses``):
          close-ups and farther views, tilted up to ``max_tilt_deg`` (default 45) about both
          image axes, rolled, chosen so that every cell of the frame (``cells``) holds
          observations; the whole plan at once, from the seed.
  strip   an aerial strip: the declared camera's attitude, centres along its image x axis
          projected on the ground plane, spaced for ``overlap`` forward overlap of the
          image footprint (default 0.6); several strips side by side at ``side_overlap``
          (default 0.3) when ``strips`` > 1.
"""

import math

import numpy as np

from ..core import Eop
from ..core.rotation import frame_from_z, opk_from_rotation
from ..errors import InputError

KINDS = ("random", "orbit", "strip", "calibration")
BOX_FRACTION = 0.2      # random: default position range, of the camera's distance to the field
JITTER_FRACTION = 0.05  # random: default look-at jitter, of the field's extent
ROLL_DEG = 10.0         # random: default roll range
OVERLAP = 0.6           # strip: default forward overlap of the image footprint
SIDE_OVERLAP = 0.3      # strip: default side overlap


def look_at(centre, target, up_ground, roll_rad=0.0):
    """R (image to ground) of a camera at ``centre`` looking at ``target`` with image-up
    near ``up_ground``, rolled by ``roll_rad`` about the viewing axis."""
    fwd = np.asarray(target, float) - np.asarray(centre, float)
    n = np.linalg.norm(fwd)
    if n == 0:
        raise InputError("a camera cannot look at its own centre")
    x, y, z = frame_from_z(-fwd, up_ground).T       # +z image axis points backwards
    c, s = math.cos(roll_rad), math.sin(roll_rad)
    x, y = c * x + s * y, -s * x + c * y
    return np.column_stack([x, y, z])


def _eop(centre, R):
    w, p, k = (float(a) for a in opk_from_rotation(R))
    return Eop(*map(float, centre), w, p, k)


def pose(kind, sc, view, n_views, seed, attempt=0, **opt):
    """The EOP of view ``view`` (0..n_views-1) of scene ``sc``."""
    if kind not in KINDS:
        raise InputError(f"unknown pose kind {kind!r}; choose one of {KINDS}")
    if kind == "calibration":
        raise InputError("calibration poses are planned all at once, for the dataset's cells and --min-visible: "
                         "dataset.config.plan (calibration_poses.plan), not one pose at a time")
    rng = np.random.default_rng([seed, view, attempt])
    C0 = sc.eop.centre
    R0 = sc.eop.R_image_to_ground
    centroid = sc.points.mean(axis=0)
    dist = float(np.linalg.norm(C0 - centroid))
    extent = float(np.linalg.norm(sc.points.max(0) - sc.points.min(0)))
    up = R0[:, 1]
    if kind == "random":
        box = opt.get("box") or BOX_FRACTION * dist
        jitter = opt.get("jitter") if opt.get("jitter") is not None else JITTER_FRACTION * extent
        roll = math.radians(opt.get("roll_deg", ROLL_DEG))
        c = C0 + rng.uniform(-box, box, 3)
        if opt.get("angle_deg") is not None:
            d = np.radians(rng.uniform(-opt["angle_deg"], opt["angle_deg"], 3))
            e = sc.eop
            return Eop(*map(float, c), e.omega_rad + d[0], e.phi_rad + d[1], e.kappa_rad + d[2])
        t = centroid + rng.uniform(-jitter, jitter, 3)
        return _eop(c, look_at(c, t, up, rng.uniform(-roll, roll)))
    if kind == "orbit":
        rel = C0 - centroid
        r = math.hypot(rel[0], rel[1])
        if r < 1e-9 * max(dist, 1.0):
            raise InputError("orbit poses need a declared camera off the field's vertical axis")
        a0 = math.atan2(rel[1], rel[0])
        a = a0 + 2 * math.pi * view / n_views
        c = np.array([centroid[0] + r * math.cos(a), centroid[1] + r * math.sin(a), C0[2]])
        return _eop(c, look_at(c, centroid, [0.0, 0.0, 1.0]))
    # strip
    overlap, side = opt.get("overlap", OVERLAP), opt.get("side_overlap", SIDE_OVERLAP)
    strips = max(1, int(opt.get("strips", 1)))
    if not (0 <= overlap < 1 and 0 <= side < 1):
        raise InputError(f"overlaps must be in [0, 1); got forward {overlap}, side {side}")
    height = abs(C0[2] - centroid[2])
    foot_x = sc.width_px * sc.pitch_mm / sc.iop.cx * height
    foot_y = sc.height_px * sc.pitch_mm / sc.iop.cy * height
    ax = R0[:, 0].copy()
    ax[2] = 0.0
    ay = R0[:, 1].copy()
    ay[2] = 0.0
    if np.linalg.norm(ax) < 1e-9 or np.linalg.norm(ay) < 1e-9:
        raise InputError("strip poses need a roughly nadir declared camera")
    ax, ay = ax / np.linalg.norm(ax), ay / np.linalg.norm(ay)
    per_strip = math.ceil(n_views / strips)
    i, j = view % per_strip, view // per_strip
    along = (i - (per_strip - 1) / 2) * (1 - overlap) * foot_x
    across = (j - (strips - 1) / 2) * (1 - side) * foot_y
    return _eop(C0 + along * ax + across * ay, R0)
