"""The camera object's pose: EOP <-> Blender's object transform (needs bpy).

A camera object with rotation_mode 'ZYX' and rotation_euler (omega, phi, kappa) has
R = R_omega R_phi R_kappa (image to ground). Ground coordinates enter Blender minus a
local origin, because Blender keeps transforms in float32: at the seed's 2000 m a float32
coordinate is rounded by up to 2000 x 2^-24 = 1.2e-4 m. Near the origin Blender's own
projection agrees with core's to a few float32 ulps of the pixel coordinate
(``tests/blender/test_camera_and_loop.py::test_native_camera_agrees_with_world_to_camera_view``).
"""

import bpy
import mathutils
import numpy as np

from ...core import Eop
from ...core.rotation import opk_from_rotation
from ...errors import InputError

SCALE_TOL = 1e-5        # a camera object's scale further from 1 than this is refused
CLIP_NEAR_FACTOR = 0.1  # clip_start at this share of the nearest target's depth ...
CLIP_FAR_FACTOR = 10.0  # ... and clip_end at this multiple of the farthest: no target is clipped
CLIP_MIN = 1e-4         # Blender refuses a clip_start of 0


def set_pose(cam_obj, eop: Eop, origin):
    cam_obj.rotation_mode = "ZYX"
    cam_obj.rotation_euler = (eop.omega_rad, eop.phi_rad, eop.kappa_rad)
    cam_obj.location = tuple(np.asarray(eop.centre) - np.asarray(origin))
    cam_obj.scale = (1.0, 1.0, 1.0)


def read_pose(cam_obj, origin) -> Eop:
    """The EOP of the camera Blender has, from its world matrix (float32 as Blender keeps it)."""
    M = np.array(cam_obj.matrix_world, dtype=float)
    R = M[:3, :3]
    scale = np.linalg.norm(R, axis=0)
    if np.any(np.abs(scale - 1) > SCALE_TOL):
        raise InputError(f"camera {cam_obj.name!r} is scaled ({scale.round(6).tolist()}); remove the scale")
    R = R / scale
    u, _, vt = np.linalg.svd(R)  # nearest rotation to the float32 matrix
    R = u @ vt
    omega, phi, kappa = (float(a) for a in opk_from_rotation(R))
    X0 = M[:3, 3] + np.asarray(origin, dtype=float)
    return Eop(*X0.tolist(), omega, phi, kappa)


def clip_to(cam_obj, points_local):
    """Clip range covering the points (local coordinates, (N, 3)) with a wide margin."""
    M = np.array(cam_obj.matrix_world, dtype=float)
    depth = -((np.asarray(points_local) - M[:3, 3]) @ M[:3, :3])[:, 2]
    front = depth[depth > 0]
    if len(front):
        cam_obj.data.clip_start = float(max(CLIP_MIN, CLIP_NEAR_FACTOR * front.min()))
        cam_obj.data.clip_end = float(CLIP_FAR_FACTOR * front.max())


def world_to_camera_view_px(scene, cam_obj, points_local):
    """Blender's own projection (bpy_extras.object_utils.world_to_camera_view) in pixels
    (u right, v down, first pixel centre 0): (N, 2)."""
    from bpy_extras.object_utils import world_to_camera_view

    r = scene.render
    W, H = r.resolution_x, r.resolution_y
    out = []
    for p in points_local:
        co = world_to_camera_view(scene, cam_obj, mathutils.Vector(p))
        out.append((co.x * W - 0.5, (1.0 - co.y) * H - 0.5))
    return np.array(out, dtype=float)


def new_camera(scene, name="dltlab camera"):
    data = bpy.data.cameras.new(name)
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    scene.camera = obj
    return obj
