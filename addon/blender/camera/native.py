"""Blender's native perspective camera <-> the seed's IOP (needs bpy).

The view plane, as Blender computes it in BKE_camera_params_compute_viewplane:
    ycor = pixel_aspect_y / pixel_aspect_x
    fit  = HORIZONTAL, VERTICAL, or for AUTO: HORIZONTAL when aspx W >= aspy H
    size = sensor_height if the *declared* fit is VERTICAL else sensor_width (AUTO too)
    viewfac = W if fit is HORIZONTAL else ycor H
    pixel width = size / (lens viewfac) at unit distance; pixel height = ycor times that
    principal point = -(shift_x viewfac, shift_y viewfac / ycor) pixels from the centre
so, for a comparator of pitch p: cx = lens viewfac p / size, cy = cx / ycor,
xp = -shift_x viewfac p, yp = -shift_y viewfac p / ycor. ``place`` writes
sensor_fit HORIZONTAL, sensor_width = W p, lens = cx, pixel aspect cy/cx; ``read_iop``
inverts the general form, for any sensor_fit. This camera has no skew: the caller
(``camera.place``) sends alpha != 0 to the OSL camera.

Depth of field (``camera.aperture``, ``dltlab.lens``): Cycles' thin lens, a round aperture
(``aperture_blades`` 0, ``aperture_ratio`` 1) of radius ``lens * 1e-3 / (2 aperture_fstop)``
Blender units (intern/cycles/blender/camera.cpp, ``blender_camera_from_object``) at the
perspective centre, focused on the plane ``focus_distance`` along the optical axis
(intern/cycles/kernel/camera/camera.h, ``camera_sample_perspective``). ``camera.place``
sets Blender's depth of field (``camera.set_dof``, for the OSL camera too); here is only
the diameter this camera's aperture gets (``aperture_diameter``).
"""

import math

from ...core import Iop
from ...errors import InputError


def _fit(cam, scene):
    r = scene.render
    W, H = r.resolution_x * r.resolution_percentage / 100, r.resolution_y * r.resolution_percentage / 100
    ax, ay = r.pixel_aspect_x, r.pixel_aspect_y
    fit = cam.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if ax * W >= ay * H else "VERTICAL"
    return fit, W, H, ay / ax


def place(cam_obj, scene, iop: Iop, width_px, height_px, pitch_mm):
    """Set ``cam_obj``'s camera data and the render resolution to the IOP (alpha ignored:
    ``camera.place`` never sends alpha != 0 here)."""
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


def aperture_diameter(cam_obj) -> float:
    """The diameter Cycles gives the perspective camera's aperture, Blender (= ground) units:
    twice ``lens * 1e-3 / (2 fstop)``, the f-stop floored at 1e-5 as Cycles does."""
    from ...lens import aperture_diameter as thin_lens_diameter

    cam = cam_obj.data
    return thin_lens_diameter(max(cam.dof.aperture_fstop, 1e-5), cam.lens)


def read_iop(cam_obj, scene, pitch_mm) -> Iop:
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
