"""Rotation in space: omega-phi-kappa and the image-to-ground rotation matrix.

Slides "Rotation in Space": the ground system is rotated until parallel to the image
system by a primary rotation omega about X, a secondary rotation phi about Y_omega and a
tertiary rotation kappa about Z_omega_phi, so that

    [X, Y, Z]^T = R_omega R_phi R_kappa [x, y, z]^T = R [x, y, z]^T

    R_omega = [[1, 0, 0], [0, cos w, -sin w], [0, sin w, cos w]]
    R_phi   = [[cos p, 0, sin p], [0, 1, 0], [-sin p, 0, cos p]]
    R_kappa = [[cos k, -sin k, 0], [sin k, cos k, 0], [0, 0, 1]]

R maps image-frame vectors to ground vectors (``R_image_to_ground``). Written out,

    r11 = cos p cos k     r12 = -cos p sin k    r13 = sin p
    r23 = -sin w cos p    r33 = cos w cos p

which the inverse uses: phi = atan2(r13, hypot(r11, r12)), omega = atan2(-r23, r33),
kappa = atan2(-r12, r11). Ranges: omega, kappa in (-pi, pi], phi in [-pi/2, pi/2].

Gimbal lock (phi = +-90 degrees): only omega + kappa (phi = +90) or kappa - omega
(phi = -90) is defined. The inverse then returns kappa = 0 and puts the whole rotation
about the (coincident) axis into omega; the returned angles reproduce R exactly. The
switch happens when hypot(r11, r12) < GIMBAL_TOL.

Blender equivalence: an object with rotation_mode 'ZYX' and rotation_euler (omega, phi,
kappa) has exactly this matrix (``tests/blender/test_camera_and_loop.py``).
"""

import numpy as np
from numpy.typing import ArrayLike

from ._validate import finite
from .errors import InputError

GIMBAL_TOL = 1e-12


def rotation_from_opk(omega_rad: ArrayLike, phi_rad: ArrayLike, kappa_rad: ArrayLike) -> np.ndarray:
    """R = R_omega R_phi R_kappa, image to ground.

    Angles in radians, any broadcastable shapes; returns (..., 3, 3).
    """
    w, p, k = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (omega_rad, phi_rad, kappa_rad)))
    finite(np.stack([w, p, k]), "omega/phi/kappa")
    cw, sw, cp, sp, ck, sk = np.cos(w), np.sin(w), np.cos(p), np.sin(p), np.cos(k), np.sin(k)
    R = np.empty(w.shape + (3, 3))
    R[..., 0, 0] = cp * ck
    R[..., 0, 1] = -cp * sk
    R[..., 0, 2] = sp
    R[..., 1, 0] = sw * sp * ck + cw * sk
    R[..., 1, 1] = -sw * sp * sk + cw * ck
    R[..., 1, 2] = -sw * cp
    R[..., 2, 0] = -cw * sp * ck + sw * sk
    R[..., 2, 1] = cw * sp * sk + sw * ck
    R[..., 2, 2] = cw * cp
    return R


def opk_from_rotation(R_image_to_ground: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(omega_rad, phi_rad, kappa_rad) from a proper rotation matrix (..., 3, 3).

    Raises InputError for a matrix that is not a rotation (|R R^T - I| > 1e-6 or det < 0).
    At gimbal lock kappa is 0 (module docstring).
    """
    R = np.asarray(R_image_to_ground, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise InputError(f"R must have shape (..., 3, 3); got {R.shape}")
    finite(R, "R")
    ortho = np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max(axis=(-1, -2))
    det = np.linalg.det(R)
    if np.any(ortho > 1e-6) or np.any(det < 0):
        raise InputError(
            f"R is not a proper rotation (max |R R^T - I| = {np.max(ortho):.3g}, det = {np.min(det):.6g})")
    cos_phi = np.hypot(R[..., 0, 0], R[..., 0, 1])
    phi = np.arctan2(R[..., 0, 2], cos_phi)
    omega = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    kappa = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    lock = cos_phi < GIMBAL_TOL
    if np.any(lock):
        up = R[..., 0, 2] > 0
        omega_lock = np.where(up, np.arctan2(R[..., 1, 0], R[..., 1, 1]),
                              np.arctan2(-R[..., 1, 0], R[..., 1, 1]))
        omega = np.where(lock, omega_lock, omega)
        kappa = np.where(lock, 0.0, kappa)
        phi = np.where(lock, np.where(up, np.pi / 2, -np.pi / 2), phi)
    return omega, phi, kappa


def wrap_angle(a_rad: ArrayLike) -> np.ndarray:
    """Wrap to (-pi, pi]: the range ``opk_from_rotation`` returns omega and kappa in."""
    a = np.asarray(a_rad, dtype=float)
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def frame_from_z(z_axis: ArrayLike, up_hint: ArrayLike) -> np.ndarray:
    """A right-handed orthonormal frame (3, 3), columns [x, y, z], whose z is ``z_axis``
    (normalised) and whose y is ``up_hint`` projected onto the plane normal to z.

    Where ``up_hint`` is parallel to z, ground +Y (then ground +X) stands in for it. Used
    for a target facing its normal and a camera looking at a point (its z points
    backwards, away from what it looks at)."""
    z = np.asarray(z_axis, float)
    n = np.linalg.norm(z)
    if not n > 0:
        raise InputError(f"a frame needs a non-zero z axis; got {z.tolist()}")
    z = z / n
    up = np.asarray(up_hint, float)
    y = up - (up @ z) * z
    if np.linalg.norm(y) < 1e-9:
        y = np.array([0.0, 1.0, 0.0]) - z[1] * z
        if np.linalg.norm(y) < 1e-9:
            y = np.array([1.0, 0.0, 0.0]) - z[0] * z
    y = y / np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z])
