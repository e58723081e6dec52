"""Blender camera <-> the seed's IOP/EOP (needs bpy).

Frames: Blender's camera looks down its local -Z with +Y up, [+x, +y, +z] == [right, up,
backward], the seed's image frame. A camera object with rotation_mode 'ZYX' and
rotation_euler (omega, phi, kappa) has R = R_omega R_phi R_kappa (image to ground).
Ground coordinates enter Blender minus a local origin, because Blender keeps transforms
in float32 (FIELD_NOTES: 3e-5 mm image error at the seed's 2000 m otherwise).

Native camera (Blender's own perspective camera; its view plane, as Blender computes it
in BKE_camera_params_compute_viewplane):
    ycor = pixel_aspect_y / pixel_aspect_x
    fit  = HORIZONTAL, VERTICAL, or for AUTO: HORIZONTAL when aspx W >= aspy H
    size = sensor_height if the *declared* fit is VERTICAL else sensor_width (AUTO too)
    viewfac = W if fit is HORIZONTAL else ycor H
    pixel width = size / (lens viewfac) at unit distance; pixel height = ycor times that
    principal point = -(shift_x viewfac, shift_y viewfac / ycor) pixels from the centre
so, for a comparator of pitch p: cx = lens viewfac p / size, cy = cx / ycor,
xp = -shift_x viewfac p, yp = -shift_y viewfac p / ycor. ``place_native`` writes
sensor_fit HORIZONTAL, sensor_width = W p, lens = cx, pixel aspect cy/cx; ``read_camera``
inverts the general form, for any sensor_fit. Blender's native camera has no skew:
alpha != 0 goes through the custom OSL camera (``blender_custom_camera``).
"""

import math

import bpy
import mathutils
import numpy as np

from .core import Eop, Iop
from .core.errors import InputError
from .core.rotation import opk_from_rotation


def _fit(cam, scene):
    r = scene.render
    W, H = r.resolution_x * r.resolution_percentage / 100, r.resolution_y * r.resolution_percentage / 100
    ax, ay = r.pixel_aspect_x, r.pixel_aspect_y
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if ax * W >= ay * H else "VERTICAL"
    return fit, W, H, ay / ax


def place_native(cam_obj, scene, iop: Iop, eop: Eop, width_px, height_px, pitch_mm, origin):
    """Set ``cam_obj`` (a camera object) and the render resolution to the seed's camera."""
    if iop.alpha != 0.0:
        raise InputError(f"Blender's native camera has no skew; alpha = {iop.alpha} needs the custom camera")
    cam = cam_obj.data
    cam.type = "PERSP"
    cam.lens_unit = "MILLIMETERS"
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = width_px * pitch_mm
    cam.sensor_height = height_px * pitch_mm
    cam.lens = iop.cx
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width_px, height_px, 100
    # fy / fx = cy / cx = aspx / aspy; Blender wants both aspects >= 1.
    if iop.cy <= iop.cx:
        r.pixel_aspect_x, r.pixel_aspect_y = 1.0, iop.cx / iop.cy
    else:
        r.pixel_aspect_x, r.pixel_aspect_y = iop.cy / iop.cx, 1.0
    ycor = r.pixel_aspect_y / r.pixel_aspect_x
    cam.shift_x = -iop.xp / (width_px * pitch_mm)
    cam.shift_y = -iop.yp * ycor / (width_px * pitch_mm)
    set_pose(cam_obj, eop, origin)


def place(cam_obj, scene, iop: Iop, eop: Eop, width_px, height_px, pitch_mm, origin, custom=None):
    """Blender's native camera wherever it can show the camera, else (alpha != 0, or
    ``custom`` True) the Cycles custom OSL camera, which only Cycles renders."""
    if custom is None:
        custom = iop.alpha != 0.0
    if custom:
        from . import blender_custom_camera

        scene.render.engine = "CYCLES"
        blender_custom_camera.place_custom(cam_obj, scene, iop, eop, width_px, height_px, pitch_mm, origin)
    else:
        place_native(cam_obj, scene, iop, eop, width_px, height_px, pitch_mm, origin)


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
    if np.any(np.abs(scale - 1) > 1e-5):
        raise InputError(f"camera {cam_obj.name!r} is scaled ({scale.round(6).tolist()}); remove the scale")
    R = R / scale
    u, _, vt = np.linalg.svd(R)  # nearest rotation to the float32 matrix
    R = u @ vt
    omega, phi, kappa = (float(a) for a in opk_from_rotation(R))
    X0 = M[:3, 3] + np.asarray(origin, dtype=float)
    return Eop(*X0.tolist(), omega, phi, kappa)


def read_native_iop(cam_obj, scene, pitch_mm) -> Iop:
    cam = cam_obj.data
    if cam.type != "PERSP":
        raise InputError(f"camera {cam_obj.name!r} is {cam.type}; a perspective camera is needed")
    fit, W, H, ycor = _fit(cam, scene)
    # the sensor size follows the declared fit (AUTO uses the width), viewfac the computed one
    size = cam.sensor_height if cam.sensor_fit == "VERTICAL" else cam.sensor_width
    viewfac = W if fit == "HORIZONTAL" else ycor * H
    if cam.lens_unit == "FOV":
        lens = 0.5 * size / math.tan(0.5 * cam.angle)  # the same number Blender derives
    else:
        lens = cam.lens
    cx = lens * viewfac * pitch_mm / size
    return Iop(-cam.shift_x * viewfac * pitch_mm, -cam.shift_y * viewfac * pitch_mm / ycor,
               cx, cx / ycor, 0.0)


def read_camera(cam_obj, scene, pitch_mm, origin):
    """(Iop, Eop, model) of a Blender camera, native or custom, in the seed's terms."""
    cam = cam_obj.data
    if cam.type == "CUSTOM":
        from . import blender_custom_camera

        iop = blender_custom_camera.read_iop(cam_obj, scene, pitch_mm)
        model = "custom"
    else:
        iop = read_native_iop(cam_obj, scene, pitch_mm)
        model = "native"
    return iop, read_pose(cam_obj, origin), model


def clip_to(cam_obj, points_local):
    """Clip range covering the points (local coordinates, (N, 3)) with a wide margin."""
    M = np.array(cam_obj.matrix_world, dtype=float)
    depth = -((np.asarray(points_local) - M[:3, 3]) @ M[:3, :3])[:, 2]
    front = depth[depth > 0]
    if len(front):
        cam_obj.data.clip_start = float(max(1e-4, 0.1 * front.min()))
        cam_obj.data.clip_end = float(10 * front.max())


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
