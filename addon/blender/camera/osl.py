"""Cycles' custom (OSL) camera for what Blender's native camera cannot show (needs bpy).

Blender's perspective camera has no skew. Cycles 4.5+ has ``camera.type = 'CUSTOM'``: an
OSL shader maps each sensor position to a ray. Ours inverts the full calibration matrix
in OpenCV's form (``dltlab.core.frames.opencv_camera``):
    u = raster.x W - 0.5,  v = (1 - raster.y) H - 0.5        (first pixel centre at 0)
    yn = (v - v0) / fy,    xn = (u - u0 - s yn) / fx          (K^-1 [u, v, 1])
    direction = normalize(xn, -yn, 1)
``camera_shader_raster_position()`` is x right, y up in 0..1, and the ray frame has +Z
forward and +Y up, so OpenCV's (x right, y down, z forward) maps to (x, -y, z). With
fx = cx/p, fy = cy/p, s = -alpha cx/p, u0 = xp/p + (W-1)/2, v0 = (H-1)/2 - yp/p this is
exactly the seed's K. The image resolution is passed as shader parameters rather than
read from ``cam:image_resolution``, which came back as zeros in an int[2].

The shader is compiled by the Cycles add-on's ``osl.update_custom_camera_shader``, which
imports the module ``oslquery`` from the bpy wheel's bundled site-packages; neither it nor
the Cycles add-on is on sys.path in a plain Python session, so ``_cycles_osl`` puts them
there. That must happen before the shader is assigned: assigning it runs Cycles' own
update callback, which imports ``oslquery`` too.
"""

import os
import sys

import bpy

from ...core import Iop
from ...core.frames import pixel_calibration_matrix
from ...errors import InputError, SetupError

TEXT_NAME = "dltlab_camera.osl"
PARAMS = ("fx", "fy", "skew", "u0", "v0", "width", "height")
SHADER = """\
// dltlab: the seed's DLT camera (K with skew, cx != cy) as a Cycles custom camera.
shader dltlab_camera(
    float fx = 1000.0, float fy = 1000.0, float skew = 0.0,
    float u0 = 0.0, float v0 = 0.0, float width = 1000.0, float height = 1000.0,
    output point position = point(0.0, 0.0, 0.0),
    output vector direction = vector(0.0, 0.0, 1.0),
    output color throughput = color(1.0, 1.0, 1.0))
{
    point r = camera_shader_raster_position();
    float pu = r[0] * width - 0.5;
    float pv = (1.0 - r[1]) * height - 0.5;
    float yn = (pv - v0) / fy;
    float xn = (pu - u0 - skew * yn) / fx;
    position = point(0.0, 0.0, 0.0);
    direction = normalize(vector(xn, -yn, 1.0));
    throughput = color(1.0, 1.0, 1.0);
}
"""


def _cycles_osl():
    local = bpy.utils.resource_path("LOCAL")  # .../bpy/5.0 in the bpy wheel
    py = f"python{sys.version_info.major}.{sys.version_info.minor}"
    for p in (os.path.join(local, "scripts", "addons_core"),
              os.path.join(local, "python", "lib", py, "site-packages")):
        if os.path.isdir(p) and p not in sys.path:
            sys.path.append(p)
    try:
        import oslquery  # noqa: F401 - what Cycles' compiler imports; fail here, with a clear line
        from cycles import osl
    except ImportError as exc:
        raise SetupError(f"the custom (OSL) camera needs Cycles' OSL tools from the bpy wheel ({exc}); "
                         "reinstall bpy==5.0.1 (make venv)") from None
    return osl


def place(cam_obj, scene, iop: Iop, width_px, height_px, pitch_mm):
    """Make ``cam_obj`` our custom OSL camera for the IOP (K with skew and cx != cy)."""
    osl = _cycles_osl()          # first: assigning the shader below runs Cycles' callback
    cam = cam_obj.data
    cam.type = "CUSTOM"
    cam.custom_mode = "INTERNAL"
    text = bpy.data.texts.get(TEXT_NAME) or bpy.data.texts.new(TEXT_NAME)
    text.from_string(SHADER)
    cam.custom_shader = text
    messages = []
    osl.update_custom_camera_shader(cam, lambda kind, msg: messages.append((kind, msg)))
    errors = [m for k, m in messages if "ERROR" in k]
    if errors or not cam.custom_bytecode:
        raise SetupError(f"Cycles could not compile dltlab's camera shader: {errors or messages}")
    K = pixel_calibration_matrix(iop, width_px, height_px, pitch_mm)
    values = {"fx": K[0, 0], "fy": K[1, 1], "skew": K[0, 1], "u0": K[0, 2], "v0": K[1, 2],
              "width": float(width_px), "height": float(height_px)}
    props = cam.cycles_custom
    for name, v in values.items():
        props[name] = float(v)  # ID properties made by the Cycles add-on from the shader
    # for the viewport and for anyone reading the camera: the nearest native description
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = width_px * pitch_mm
    cam.lens = iop.cx
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width_px, height_px, 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    scene.cycles.shading_system = False  # OSL shading is not needed; the camera shader runs anyway


def shader_params(cam_obj) -> dict:
    """The shader's camera parameters as Blender stores them (float32)."""
    return {k: float(cam_obj.data.cycles_custom[k]) for k in ("fx", "fy", "skew", "u0", "v0")}


def read_iop(cam_obj, scene, pitch_mm) -> Iop:
    """IOP from our custom camera's shader parameters (as Blender stores them, float32)."""
    cam = cam_obj.data
    if cam.custom_mode != "INTERNAL" or cam.custom_shader is None or cam.custom_shader.as_string() != SHADER:
        raise InputError(f"camera {cam_obj.name!r} uses a custom shader that is not dltlab's camera")
    p = cam.cycles_custom
    fx, fy, s, u0, v0, W, H = (float(p[n]) for n in PARAMS)
    r = scene.render
    if (round(W), round(H)) != (r.resolution_x, r.resolution_y):
        raise InputError(f"camera {cam_obj.name!r}: shader resolution {W:g}x{H:g} differs from the render's "
                         f"{r.resolution_x}x{r.resolution_y}")
    return Iop((u0 - (W - 1) / 2) * pitch_mm, ((H - 1) / 2 - v0) * pitch_mm, fx * pitch_mm, fy * pitch_mm, -s / fx)
