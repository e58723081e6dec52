"""A camera that moves during the exposure, and a rolling shutter (``camera.motion``): the
model, and the truth it gives (pure: numpy and scipy).

Time. t in seconds from the middle of the exposure (the view's pose, ``sc.eop``, is the
pose at t = 0: the mid-exposure pose the dataset's exports give). The pose moves linearly:
    X0(t) = X0 + velocity t,   (omega, phi, kappa)(t) = (omega, phi, kappa) + angular_velocity t

Rows. Pixel rows are read top to bottom over readout_s; row j (v = j at its centre, v
down, first row 0) is exposed during [t_row(j) - exposure_s / 2, t_row(j) + exposure_s / 2]
with
    t_row(j) = ((j + 1) / H - 1/2) readout_s
readout_s = 0 is a global shutter (every row at t = 0). The truth takes a target's row
time at its image's continuous v, t_row(v): a target covers many rows, each read at its
own time, and their mean is the time at its centre (rounding v to one row would put a
sawtooth of half a row's time into the truth).

That is Cycles' rolling shutter (intern/cycles/kernel/camera/camera.h, ``camera_sample``):
each sample's time over the shutter interval, in 0..1, is
    time = (s - 1/2) d + (r - 1/2)(1 - d) + 1/2,   r = 1 - y / H
with s the shutter sample (uniform: Blender's default flat shutter curve), d the
rolling_shutter_duration and y the pixel row counted from the bottom (y = H - 1 - j), so
r = (j + 1) / H. With the shutter interval S = exposure_s + readout_s (Blender's
motion_blur_shutter, in frames of 1 s: ``blender.camera.motion``) and d = exposure_s / S,
a row sees exactly the window above. ``tests/blender/test_camera_motion.py`` checks which way the
rows run on a render.

Cycles' pose between. Blender hands Cycles the camera's pose at three times, the shutter's
opening (t = -S/2), middle and close (+S/2), and Cycles interpolates between the two
that bracket a sample's time: the position linearly, the rotation by quaternion slerp
(``transform_motion_array_interpolate``, intern/cycles/util/transform.h; a normalised
lerp where the quaternions' cosine exceeds 0.9995, as Cycles' ``quat_interpolate`` does).
``pose_at`` is that: the linear model at the three times, Cycles' interpolation between
them. Between the keyframes it departs from the linear model by a second-order angle
(within 0.001 degrees at 30-45 degrees per second over 30 ms, ``tests/test_motion.py``); the
truth follows Cycles, not the linear model.

The truth a view records, per target (``observed``): the image point the sensor
integrates. A target moving through the rows is recorded only while the row at its image
is open; its recorded image is the average, over every time it is recorded, of its
projection through ``pose_at``. That average is computed by sampling time finely around
the times its row is open, bracketed first on a coarse grid over the whole shutter (a
target moving down the frame with the readout stays in open rows much longer than one
exposure), SAMPLES_PER_EXPOSURE per exposure; ``t_row`` is the mean time at which it was
recorded. For a disc that is its centre's
image: the eccentricity of a disc's image is the same as a still camera's, and the
dataset's truth of a still view is its centre's projection too.
"""

import math
from dataclasses import dataclass

import numpy as np

from .core import Eop
from .core.frames import project_to_pixels

SAMPLES_PER_EXPOSURE = 4096    # time samples across a row's exposure window (``observed``)
NLERP_COS = 0.9995             # Cycles' quat_interpolate lerps above this cosine


@dataclass(frozen=True)
class Motion:
    velocity: np.ndarray                 # (3,) ground units per second
    angular_velocity_rad_s: np.ndarray   # (3,) omega, phi, kappa per second
    exposure_s: float
    readout_s: float

    @classmethod
    def from_block(cls, m: dict) -> "Motion":
        """From a scene's camera.motion block (``scene_file``, defaults filled)."""
        return cls(np.asarray(m["velocity"], float), np.radians(np.asarray(m["angular_velocity_deg_s"], float)),
                   float(m["exposure_s"]), float(m["readout_s"]))

    @property
    def shutter_s(self) -> float:
        """Blender's shutter interval: the first row's opening to the last row's close."""
        return self.exposure_s + self.readout_s

    @property
    def rolling_shutter_duration(self) -> float:
        """Cycles' rolling_shutter_duration: a row's exposure over the shutter interval."""
        return self.exposure_s / self.shutter_s

    def linear_pose(self, eop: Eop, t_s: float) -> Eop:
        """The linear model's pose at ``t_s`` (the keyframes Blender is given)."""
        c = np.asarray(eop.centre, float) + self.velocity * t_s
        a = np.array([eop.omega_rad, eop.phi_rad, eop.kappa_rad]) + self.angular_velocity_rad_s * t_s
        return Eop(*c.tolist(), *a.tolist())

    def keyframe_times_s(self):
        """The three times Blender gives Cycles the camera's pose at."""
        h = self.shutter_s / 2
        return (-h, 0.0, h)


def row_time_s(row, height_px, readout_s):
    """t_row(j) of pixel row(s) ``row`` (0 at the top; see the module docstring)."""
    return ((np.asarray(row, float) + 1.0) / height_px - 0.5) * readout_s


def _quat(R):
    from scipy.spatial.transform import Rotation
    return Rotation.from_matrix(R).as_quat()          # x, y, z, w


def _slerp(q1, q2, t):
    """Cycles' quat_interpolate for (T,) times ``t`` in 0..1."""
    c = float(np.dot(q1, q2))
    if c > NLERP_COS:
        q = (1 - t)[:, None] * q1 + t[:, None] * q2
        return q / np.linalg.norm(q, axis=1, keepdims=True)
    theta = math.acos(max(-1.0, min(1.0, c)))
    qp = q2 - q1 * c
    qp = qp / np.linalg.norm(qp)
    return np.cos(theta * t)[:, None] * q1 + np.sin(theta * t)[:, None] * qp


def pose_at(motion: Motion, eop: Eop, t_s):
    """(T, 3) perspective centres and (T, 3, 3) rotations (image to ground) at times
    ``t_s`` (T,), as Cycles renders them (see the module docstring)."""
    from scipy.spatial.transform import Rotation

    t = np.atleast_1d(np.asarray(t_s, float))
    keys = [motion.linear_pose(eop, k) for k in motion.keyframe_times_s()]
    h = motion.shutter_s / 2
    # Cycles' time in 0..1 over the shutter, and the bracketing pair of its three steps
    tau = np.clip((t + h) / motion.shutter_s, 0.0, 1.0)
    step = np.minimum((tau * 2).astype(int), 1)
    f = tau * 2 - step
    C = np.empty((len(t), 3))
    R = np.empty((len(t), 3, 3))
    for s in (0, 1):
        m = step == s
        if not m.any():
            continue
        a, b = keys[s], keys[s + 1]
        C[m] = (1 - f[m])[:, None] * np.asarray(a.centre) + f[m][:, None] * np.asarray(b.centre)
        R[m] = Rotation.from_quat(_slerp(_quat(a.R_image_to_ground), _quat(b.R_image_to_ground), f[m])).as_matrix()
    return C, R


def project_through(points, iop, eop, C, R, width_px, height_px, pitch_mm, dist):
    """(T, N, 2) pixels of ``points`` (N, 3) through the poses (C, R) (T of them), NaN where
    not imaged. Each point is carried into the camera frame of its pose and back out through
    ``eop``'s, so that one projection through ``eop`` images them all."""
    P = np.asarray(points, float)
    cam = np.einsum("tji,tnj->tni", R, P[None] - C[:, None])          # R^T (X - C): the camera frame
    X = np.asarray(eop.centre, float) + cam @ eop.R_image_to_ground.T   # the same ray through eop
    uv = project_to_pixels(X.reshape(-1, 3), iop, eop, width_px, height_px, pitch_mm, dist).uv
    return uv.reshape(len(C), len(P), 2)


def observed(points, iop, eop: Eop, motion: Motion, width_px, height_px, pitch_mm, dist=None):
    """The rolling-shutter truth of ``points`` (N, 3): (uv (N, 2), uv_global (N, 2): the
    mid-exposure pose's projection, t_row (N,): the mean time, s from mid-exposure, at which
    each was recorded). NaN where a point is not imaged."""
    P = np.asarray(points, float)
    uv_global = project_to_pixels(P, iop, eop, width_px, height_px, pitch_mm, dist).uv
    n = len(P)
    uv = np.full((n, 2), np.nan)
    t_row = np.full(n, np.nan)
    h = motion.shutter_s / 2
    # where each point is across the shutter, coarsely: the time its row is read
    coarse_t = np.linspace(-h, h, 257)
    C, R = pose_at(motion, eop, coarse_t)
    coarse = project_through(P, iop, eop, C, R, width_px, height_px, pitch_mm, dist)
    step = coarse_t[1] - coarse_t[0]
    for i in range(n):
        v = coarse[:, i, 1]
        ok = np.isfinite(v)
        if not ok.any():
            continue
        # the times its row is open: |t - t_row(v(t))| <= exposure / 2, bracketed on the coarse grid
        # (where it holds, or where t - t_row(v(t)) crosses either bound between two samples)
        g = np.where(ok, coarse_t - row_time_s(np.where(ok, v, 0.0), height_px, motion.readout_s), np.nan)
        e2 = motion.exposure_s / 2
        near = np.abs(g) <= e2
        for bound in (-e2, e2):
            flip = np.flatnonzero(np.diff(np.sign(g - bound)) != 0)
            near[flip] = near[flip + 1] = True
        near &= ok
        if not near.any():
            continue
        lo, hi = max(-h, coarse_t[near].min() - step), min(h, coarse_t[near].max() + step)
        samples = int(min(200000, 2 * SAMPLES_PER_EXPOSURE * max(1.0, (hi - lo) / (2 * motion.exposure_s)))) + 1
        t = np.linspace(lo, hi, samples)
        Cf, Rf = pose_at(motion, eop, t)
        fine = project_through(P[i:i + 1], iop, eop, Cf, Rf, width_px, height_px, pitch_mm, dist)[:, 0]
        vf = fine[:, 1]
        inside = np.isfinite(vf) & (vf >= -0.5) & (vf < height_px - 0.5)
        seen = inside & (np.abs(t - row_time_s(np.where(inside, vf, 0.0), height_px, motion.readout_s))
                         <= motion.exposure_s / 2)
        if seen.any():
            uv[i] = fine[seen].mean(axis=0)
            t_row[i] = float(t[seen].mean())
    return uv, uv_global, t_row
