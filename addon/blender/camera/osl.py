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

With lens distortion (``dltlab.core.distortion``: OpenCV's k1, k2, p1, p2, k3, k4, k5, k6
in its normalised frame) the pixel's normalised position is the *distorted* one, and the
shader finds the ray whose distorted image it is: Newton's method on the forward model
with its analytic Jacobian, started at the distorted point, NEWTON_ITERATIONS at most and
stopped once the step is below 1e-7 of the point (OSL computes in float32: that is its
precision, about 1e-7 of the normalised radius, or 1e-4 px at a 1000 px focal length --
the raster position itself is float32 too). The image inside the frame is unfolded
(``scene_file`` refuses coefficients that fold it), so the root started there is the
right one. With every coefficient 0 the iteration is skipped: the skew camera's rays are
the same as without distortion support.

With an aperture (``camera.aperture``, ``dltlab.lens``) the camera gets SHADER_THIN_LENS:
the same shader, whose ray starts at a point of the lens and aims where the pixel's chief
ray (the ray above, distortion and skew included) meets the plane in focus, camera z =
``cam:focal_distance``, as Cycles' perspective camera does (intern/cycles/kernel/camera/
camera.h, ``camera_sample_perspective``); so the chief ray's projection stays the truth. The
lens point is ``cam:aperture_position`` (Blender manual, render/cycles/osl/camera.rst:
"a random position on the aperture, taking into account its size, shape and aspect ratio"
of the depth-of-field settings): Cycles' own aperture sample times ``cam:aperture_size``
(intern/cycles/kernel/osl/services.cpp, ``get_camera_attribute``), which for a custom
camera is 1 / (2 fstop), with no lens in it (intern/cycles/blender/camera.cpp,
``blender_camera_from_object``; the perspective camera's is lens * 1e-3 / (2 fstop)). The
shader multiplies it by its parameter ``lens_ground``, cx in ground units (cx_mm / 1000,
``lens.MM_PER_GROUND_UNIT``), giving both cameras the same aperture. Without Blender's
depth of field (focal distance 0) it renders a pinhole. A scene without an aperture keeps
SHADER, unchanged.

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
from ...core.distortion import NAMES as DIST_NAMES
from ...core.distortion import Distortion
from ...core.frames import pixel_calibration_matrix
from ...errors import InputError, SetupError
from ...lens import MM_PER_GROUND_UNIT

TEXT_NAME = "dltlab_camera.osl"
TEXT_NAME_THIN_LENS = "dltlab_camera_thin_lens.osl"   # its own text: two cameras may differ
PARAMS = ("fx", "fy", "skew", "u0", "v0", "width", "height")
NEWTON_ITERATIONS = 20
SHADER = """\
// dltlab: the seed's DLT camera (K with skew, cx != cy) and OpenCV's lens distortion
// (k1 k2 p1 p2 k3 k4 k5 k6, normalised frame) as a Cycles custom camera.
shader dltlab_camera(
    float fx = 1000.0, float fy = 1000.0, float skew = 0.0,
    float u0 = 0.0, float v0 = 0.0, float width = 1000.0, float height = 1000.0,
    float k1 = 0.0, float k2 = 0.0, float p1 = 0.0, float p2 = 0.0, float k3 = 0.0,
    float k4 = 0.0, float k5 = 0.0, float k6 = 0.0,
    output point position = point(0.0, 0.0, 0.0),
    output vector direction = vector(0.0, 0.0, 1.0),
    output color throughput = color(1.0, 1.0, 1.0))
{
    point r = camera_shader_raster_position();
    float pu = r[0] * width - 0.5;
    float pv = (1.0 - r[1]) * height - 0.5;
    float yd = (pv - v0) / fy;
    float xd = (pu - u0 - skew * yd) / fx;
    float x = xd;
    float y = yd;
    if (k1 != 0.0 || k2 != 0.0 || p1 != 0.0 || p2 != 0.0 || k3 != 0.0 ||
        k4 != 0.0 || k5 != 0.0 || k6 != 0.0) {
        for (int i = 0; i < NEWTON_ITERATIONS; i++) {
            float r2 = x * x + y * y;
            float num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            float den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6));
            float f = num / den;
            float g = 2.0 * ((k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)) * den
                             - num * (k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2))) / (den * den);
            float ex = x * f + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xd;
            float ey = y * f + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - yd;
            float a = f + x * x * g + 2.0 * p1 * y + 6.0 * p2 * x;
            float b = x * y * g + 2.0 * p1 * x + 2.0 * p2 * y;
            float e = f + y * y * g + 6.0 * p1 * y + 2.0 * p2 * x;
            float det = a * e - b * b;
            float sx = (e * ex - b * ey) / det;
            float sy = (a * ey - b * ex) / det;
            x -= sx;
            y -= sy;
            if (abs(sx) + abs(sy) <= 1e-7 * (1.0 + abs(x) + abs(y)))
                break;
        }
    }
    position = point(0.0, 0.0, 0.0);
    direction = normalize(vector(x, -y, 1.0));
    throughput = color(1.0, 1.0, 1.0);
}
""".replace("NEWTON_ITERATIONS", str(NEWTON_ITERATIONS))

# The thin lens (``camera.aperture``): SHADER with the ray through a lens point instead of
# the centre. A scene without an aperture keeps SHADER itself, text and bytecode, so its
# render cannot change.
_PINHOLE_RAY = """\
    position = point(0.0, 0.0, 0.0);
    direction = normalize(vector(x, -y, 1.0));
"""
_THIN_LENS_RAY = """\
    // the thin lens (dltlab.lens): Cycles' aperture sample, a point of the disc of radius
    // 1/(2N) in units of the lens for a custom camera, times the lens in ground units; the
    // ray from it to where the chief ray meets the plane in focus (camera z = focus)
    point lens_uv = point(0.0, 0.0, 0.0);
    float focus = 0.0;
    getattribute("cam:aperture_position", lens_uv);
    getattribute("cam:focal_distance", focus);
    vector chief = vector(x, -y, 1.0);
    if (focus > 0.0) {
        position = point(lens_uv[0] * lens_ground, lens_uv[1] * lens_ground, 0.0);
        direction = normalize(chief * focus - position);
    } else {
        position = point(0.0, 0.0, 0.0);
        direction = normalize(chief);
    }
"""
assert SHADER.count(_PINHOLE_RAY) == 1
SHADER_THIN_LENS = SHADER.replace("(k1 k2 p1 p2 k3 k4 k5 k6, normalised frame) as a Cycles custom camera.",
                                  "(k1 k2 p1 p2 k3 k4 k5 k6, normalised frame) as a Cycles custom camera,\n"
                                  "// behind a thin lens (Blender's depth of field).") \
    .replace("    float k4 = 0.0, float k5 = 0.0, float k6 = 0.0,\n",
             "    float k4 = 0.0, float k5 = 0.0, float k6 = 0.0, float lens_ground = 0.0,\n") \
    .replace(_PINHOLE_RAY, _THIN_LENS_RAY)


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


def place(cam_obj, scene, iop: Iop, width_px, height_px, pitch_mm, dist: Distortion | None = None,
          thin_lens: bool = False):
    """Make ``cam_obj`` our custom OSL camera for the IOP (K with skew and cx != cy) and
    the lens distortion ``dist`` (None: none); ``thin_lens``: behind Blender's depth of
    field (SHADER_THIN_LENS; ``camera.set_dof`` sets it)."""
    osl = _cycles_osl()          # first: assigning the shader below runs Cycles' callback
    cam = cam_obj.data
    cam.type = "CUSTOM"
    cam.custom_mode = "INTERNAL"
    name, source = (TEXT_NAME_THIN_LENS, SHADER_THIN_LENS) if thin_lens else (TEXT_NAME, SHADER)
    text = bpy.data.texts.get(name) or bpy.data.texts.new(name)
    text.from_string(source)
    cam.custom_shader = text
    messages = []
    osl.update_custom_camera_shader(cam, lambda kind, msg: messages.append((kind, msg)))
    errors = [m for k, m in messages if "ERROR" in k]
    if errors or not cam.custom_bytecode:
        raise SetupError(f"Cycles could not compile dltlab's camera shader: {errors or messages}")
    K = pixel_calibration_matrix(iop, width_px, height_px, pitch_mm)
    values = {"fx": K[0, 0], "fy": K[1, 1], "skew": K[0, 1], "u0": K[0, 2], "v0": K[1, 2],
              "width": float(width_px), "height": float(height_px),
              **dict(zip(DIST_NAMES, (dist or Distortion()).as_array().tolist()))}
    if thin_lens:
        values["lens_ground"] = iop.cx / MM_PER_GROUND_UNIT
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
    """The shader's camera parameters as Blender stores them (float64 ID properties; the
    shader computes with their float32 rounding)."""
    names = ("fx", "fy", "skew", "u0", "v0") + DIST_NAMES + (("lens_ground",) if has_thin_lens(cam_obj) else ())
    return {k: float(cam_obj.data.cycles_custom[k]) for k in names}


def has_thin_lens(cam_obj) -> bool:
    """Whether the camera's shader is SHADER_THIN_LENS (it renders Blender's depth of field)."""
    shader = cam_obj.data.custom_shader
    return shader is not None and shader.as_string() == SHADER_THIN_LENS


def aperture_diameter(cam_obj) -> float | None:
    """The diameter of our custom camera's aperture, ground units: twice Cycles'
    1 / (2 fstop) (f-stop floored at 1e-5, as Cycles does) times ``lens_ground``; None for
    SHADER, which has no lens."""
    _check_ours(cam_obj)
    if not has_thin_lens(cam_obj):
        return None
    from ...lens import aperture_diameter as thin_lens_diameter

    cam = cam_obj.data
    lens_mm = float(cam.cycles_custom["lens_ground"]) * MM_PER_GROUND_UNIT
    return thin_lens_diameter(max(cam.dof.aperture_fstop, 1e-5), lens_mm)


def read_distortion(cam_obj) -> Distortion | None:
    """The lens distortion of our custom camera from its shader parameters (as Blender
    stores them, float64; the shader renders with their float32 rounding), or None when
    every coefficient is 0."""
    _check_ours(cam_obj)
    d = Distortion(*(float(cam_obj.data.cycles_custom[k]) for k in DIST_NAMES))
    return None if d.is_zero else d


def _check_ours(cam_obj):
    cam = cam_obj.data
    if cam.custom_mode != "INTERNAL" or cam.custom_shader is None or \
            cam.custom_shader.as_string() not in (SHADER, SHADER_THIN_LENS):
        raise InputError(f"camera {cam_obj.name!r} uses a custom shader that is not dltlab's camera")


def read_iop(cam_obj, scene, pitch_mm) -> Iop:
    """IOP from our custom camera's shader parameters (as Blender stores them, float64;
    the shader computes with their float32 rounding, a relative difference below 6e-8)."""
    _check_ours(cam_obj)
    p = cam_obj.data.cycles_custom
    fx, fy, s, u0, v0, W, H = (float(p[n]) for n in PARAMS)
    r = scene.render
    if (round(W), round(H)) != (r.resolution_x, r.resolution_y):
        raise InputError(f"camera {cam_obj.name!r}: shader resolution {W:g}x{H:g} differs from the render's "
                         f"{r.resolution_x}x{r.resolution_y}")
    return Iop((u0 - (W - 1) / 2) * pitch_mm, ((H - 1) / 2 - v0) * pitch_mm, fx * pitch_mm, fy * pitch_mm, -s / fx)
