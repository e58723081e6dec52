"""The add-on's data: one PropertyGroup on objects (``Object.dltlab``, used on cameras:
the seed's IOP in comparator mm, the EOP, the pixel grid, the local origin) and one on
scenes (``Scene.dltlab``: targets, the loaded scene file, the last report). Editing a
camera property moves the camera at once (needs bpy)."""

import bpy
import numpy as np
from bpy.props import EnumProperty, FloatProperty, FloatVectorProperty, IntProperty, StringProperty

from ..blender import camera
from ..core import Distortion, Eop, Iop
from ..core.distortion import check_no_fold
from ..errors import InputError, SetupError
from ..scene_file import CUSTOM_CAMERA_ENGINE, DEFAULT_DICTIONARY

_updating = False  # set while the add-on itself writes properties (no feedback loop)


def is_camera(obj):
    return obj is not None and obj.type == "CAMERA"


def iop_eop(p):
    """(Iop, Eop) of a camera's dltlab properties (mm, ground units, radians)."""
    return (Iop(p.xp_mm, p.yp_mm, p.cx_mm, p.cy_mm, p.alpha),
            Eop(p.X0, p.Y0, p.Z0, p.omega, p.phi, p.kappa))


DIST_PROPS = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")   # OpenCV's order (core.distortion.NAMES)


def distortion(p):
    """The lens distortion of a camera's dltlab properties (None: all coefficients 0);
    InputError for coefficients that fold the image over inside its frame."""
    d = Distortion(*(getattr(p, k) for k in DIST_PROPS))
    if d.is_zero:
        return None
    check_no_fold(d, iop_eop(p)[0], p.width_px * p.pixel_pitch_mm / 2, p.height_px * p.pixel_pitch_mm / 2)
    return d


def camera_from_props(obj, scene):
    """Place the Blender camera ``obj`` from its dltlab properties (native or custom).
    The custom camera renders only in Cycles, so placing one switches the render engine:
    otherwise the user would render a camera other than the one in the panel."""
    p = obj.dltlab
    iop, eop = iop_eop(p)
    model = camera.place(obj, scene, iop, eop, p.width_px, p.height_px, p.pixel_pitch_mm,
                         np.array(p.origin, dtype=float), dist=distortion(p))
    if model == "custom":
        scene.render.engine = CUSTOM_CAMERA_ENGINE


def props_from_camera(obj, scene):
    """Read any Blender camera back into its dltlab properties (the inverse mapping)."""
    global _updating
    p = obj.dltlab
    iop, eop, _ = camera.read_camera(obj, scene, p.pixel_pitch_mm, np.array(p.origin, dtype=float))
    dist = camera.read_distortion(obj) or Distortion()
    r = scene.render
    _updating = True
    try:
        p.width_px, p.height_px = r.resolution_x * r.resolution_percentage // 100, \
            r.resolution_y * r.resolution_percentage // 100
        p.xp_mm, p.yp_mm, p.cx_mm, p.cy_mm, p.alpha = iop.xp, iop.yp, iop.cx, iop.cy, iop.alpha
        p.X0, p.Y0, p.Z0 = eop.X0, eop.Y0, eop.Z0
        p.omega, p.phi, p.kappa = eop.omega_rad, eop.phi_rad, eop.kappa_rad
        for k in DIST_PROPS:
            setattr(p, k, getattr(dist, k))
    finally:
        _updating = False


def set_props(obj, sc):
    """Write a validated scene's camera into ``obj.dltlab`` without triggering updates."""
    global _updating
    p = obj.dltlab
    _updating = True
    try:
        p.xp_mm, p.yp_mm, p.cx_mm, p.cy_mm, p.alpha = sc.iop.xp, sc.iop.yp, sc.iop.cx, sc.iop.cy, sc.iop.alpha
        p.X0, p.Y0, p.Z0 = sc.eop.X0, sc.eop.Y0, sc.eop.Z0
        p.omega, p.phi, p.kappa = sc.eop.omega_rad, sc.eop.phi_rad, sc.eop.kappa_rad
        p.width_px, p.height_px, p.pixel_pitch_mm = sc.width_px, sc.height_px, sc.pitch_mm
        p.origin = sc.origin.tolist()
        for k in DIST_PROPS:
            setattr(p, k, getattr(sc.dist or Distortion(), k))
    finally:
        _updating = False


def _on_edit(self, context):
    obj = self.id_data
    if _updating or not is_camera(obj):
        return
    try:
        camera_from_props(obj, context.scene)
    except (InputError, SetupError) as exc:  # a value the camera cannot take: leave it as it was
        print(f"dltlab: {exc}")


def _mm(name, default, minimum=None):
    kw = {"min": minimum} if minimum is not None else {}
    return FloatProperty(name=name, default=default, subtype="DISTANCE_CAMERA", precision=6, update=_on_edit, **kw)


class DLTLAB_PG_camera(bpy.types.PropertyGroup):
    """The seed's DLT camera on a Blender camera object (IOP in comparator mm)."""

    xp_mm: _mm("xp", 0.0)
    yp_mm: _mm("yp", 0.0)
    cx_mm: _mm("cx", 50.0, 1e-6)
    cy_mm: _mm("cy", 50.0, 1e-6)
    alpha: FloatProperty(name="alpha", description="Non-orthogonality of the comparator axes (shear of K)",
                         default=0.0, subtype="ANGLE", precision=6, update=_on_edit)
    X0: FloatProperty(name="X0", default=0.0, subtype="DISTANCE", precision=6, update=_on_edit)
    Y0: FloatProperty(name="Y0", default=0.0, subtype="DISTANCE", precision=6, update=_on_edit)
    Z0: FloatProperty(name="Z0", default=10.0, subtype="DISTANCE", precision=6, update=_on_edit)
    omega: FloatProperty(name="omega", description="Primary rotation, about X", subtype="ANGLE", update=_on_edit)
    phi: FloatProperty(name="phi", description="Secondary rotation, about Y_omega", subtype="ANGLE", update=_on_edit)
    kappa: FloatProperty(name="kappa", description="Tertiary rotation, about Z_omega_phi", subtype="ANGLE",
                         update=_on_edit)
    width_px: IntProperty(name="Width (px)", default=1920, min=1, max=16384, update=_on_edit)
    height_px: IntProperty(name="Height (px)", default=1080, min=1, max=16384, update=_on_edit)
    pixel_pitch_mm: FloatProperty(name="Pixel pitch", default=0.005, min=1e-6, subtype="DISTANCE_CAMERA",
                                  precision=6, update=_on_edit)
    origin: FloatVectorProperty(name="Local origin", size=3, subtype="TRANSLATION",
                                description="Ground coordinates of Blender's origin (float32 transforms stay small)",
                                update=_on_edit)
    # lens distortion, OpenCV's coefficients (docs/distortion.md); non-zero needs the custom camera
    k1: FloatProperty(name="k1", description="Radial distortion, r^2 (OpenCV's k1)", precision=8, update=_on_edit)
    k2: FloatProperty(name="k2", description="Radial distortion, r^4 (OpenCV's k2)", precision=8, update=_on_edit)
    p1: FloatProperty(name="p1", description="Tangential distortion (OpenCV's p1)", precision=8, update=_on_edit)
    p2: FloatProperty(name="p2", description="Tangential distortion (OpenCV's p2)", precision=8, update=_on_edit)
    k3: FloatProperty(name="k3", description="Radial distortion, r^6 (OpenCV's k3)", precision=8, update=_on_edit)
    k4: FloatProperty(name="k4", description="Rational model, denominator r^2 (OpenCV's k4)", precision=8,
                      update=_on_edit)
    k5: FloatProperty(name="k5", description="Rational model, denominator r^4 (OpenCV's k5)", precision=8,
                      update=_on_edit)
    k6: FloatProperty(name="k6", description="Rational model, denominator r^6 (OpenCV's k6)", precision=8,
                      update=_on_edit)


class DLTLAB_PG_scene(bpy.types.PropertyGroup):
    target_kind: EnumProperty(name="Kind", items=[("disc", "Discs", "Emissive discs"),
                                                  ("aruco", "ArUco", "Coded ArUco markers"),
                                                  ("charuco", "ChArUco", "ChArUco boards (from a scene file)")],
                              default="disc")
    target_size: FloatProperty(name="Size", description="Disc diameter or marker side (ground units)",
                               default=0.05, min=1e-6, subtype="DISTANCE")
    dictionary: StringProperty(name="Dictionary", default=DEFAULT_DICTIONARY)
    generator: EnumProperty(name="Layout", items=[("GRID", "Grid", "A grid in the image, on depth levels"),
                                                  ("RANDOM", "Random", "Random image positions, on depth levels")],
                            default="GRID")
    columns: IntProperty(name="Columns", default=6, min=2, max=60)
    rows: IntProperty(name="Rows", default=4, min=2, max=60)
    levels: IntProperty(name="Depth levels", default=3, min=2, max=10)
    near: FloatProperty(name="Nearest", default=8.0, min=1e-6, subtype="DISTANCE")
    far: FloatProperty(name="Farthest", default=10.0, min=1e-6, subtype="DISTANCE")
    seed: IntProperty(name="Seed", default=0, min=0)
    output_dir: StringProperty(name="Report folder", subtype="DIR_PATH",
                               description="Where the check writes its report (empty: beside the .blend)")
    scene_json: StringProperty(name="Scene file content", options={"HIDDEN"})
    report_json: StringProperty(name="Last report", options={"HIDDEN"})
    report_dir: StringProperty(name="Last report folder", options={"HIDDEN"})
