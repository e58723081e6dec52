"""The add-on's Blender side: properties, operators and the sidebar panel (needs bpy).

Everything here is a thin layer over the modules the command line uses: camera placement
(``blender_camera``, ``blender_custom_camera``), targets (``blender_targets``), scene
files (``scene``, ``blender_scene_io``) and the loop (``pipeline.check_steps``).
Data: one PropertyGroup on objects (``Object.dltlab``, used on cameras) and one on
scenes (``Scene.dltlab``: targets, the loaded scene file, the last report).
"""

import json
import os
import tempfile
from pathlib import Path

import bpy
import numpy as np
from bpy.props import (EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)

from .core import Eop, Iop
from .core.errors import InputError

_updating = False  # set while the add-on itself writes properties (no feedback loop)


def _is_camera(obj):
    return obj is not None and obj.type == "CAMERA"


def camera_from_props(obj, scene):
    """Place the Blender camera ``obj`` from its dltlab properties (native or custom)."""
    from . import blender_camera

    p = obj.dltlab
    iop = Iop(p.xp_mm, p.yp_mm, p.cx_mm, p.cy_mm, p.alpha)
    eop = Eop(p.X0, p.Y0, p.Z0, p.omega, p.phi, p.kappa)
    blender_camera.place(obj, scene, iop, eop, p.width_px, p.height_px, p.pixel_pitch_mm,
                         np.array(p.origin, dtype=float))


def props_from_camera(obj, scene):
    """Read any Blender camera back into its dltlab properties (the inverse mapping)."""
    global _updating
    from . import blender_camera

    p = obj.dltlab
    iop, eop, _ = blender_camera.read_camera(obj, scene, p.pixel_pitch_mm, np.array(p.origin, dtype=float))
    r = scene.render
    _updating = True
    try:
        p.width_px, p.height_px = r.resolution_x * r.resolution_percentage // 100, \
            r.resolution_y * r.resolution_percentage // 100
        p.xp_mm, p.yp_mm, p.cx_mm, p.cy_mm, p.alpha = iop.xp, iop.yp, iop.cx, iop.cy, iop.alpha
        p.X0, p.Y0, p.Z0 = eop.X0, eop.Y0, eop.Z0
        p.omega, p.phi, p.kappa = eop.omega_rad, eop.phi_rad, eop.kappa_rad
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
    finally:
        _updating = False


def _on_edit(self, context):
    obj = self.id_data
    if _updating or not _is_camera(obj):
        return
    try:
        camera_from_props(obj, context.scene)
    except InputError as exc:  # a value the camera cannot take: leave the camera as it was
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


class DLTLAB_PG_scene(bpy.types.PropertyGroup):
    target_kind: EnumProperty(name="Kind", items=[("disc", "Discs", "Emissive discs"),
                                                  ("aruco", "ArUco", "Coded ArUco markers")], default="disc")
    target_size: FloatProperty(name="Size", description="Disc diameter or marker side (ground units)",
                               default=0.05, min=1e-6, subtype="DISTANCE")
    dictionary: StringProperty(name="Dictionary", default="DICT_4X4_250")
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


# ------------------------------------------------------------------ operators
class _CameraOperator:
    @classmethod
    def poll(cls, context):
        if not _is_camera(context.active_object):
            cls.poll_message_set("The active object must be a camera")
            return False
        return True


class _OrientationOperator(_CameraOperator):
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            type(self).action(context.active_object, context.scene)
        except InputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return {"FINISHED"}


class DLTLAB_OT_apply_orientation(_OrientationOperator, bpy.types.Operator):
    """Set the active camera from the panel's interior and exterior orientation"""

    bl_idname = "dltlab.apply_orientation"
    bl_label = "Apply to camera"
    action = staticmethod(camera_from_props)


class DLTLAB_OT_read_orientation(_OrientationOperator, bpy.types.Operator):
    """Read the active camera (placed by hand or not) back into omega-phi-kappa and IOP"""

    bl_idname = "dltlab.read_orientation"
    bl_label = "Read from camera"
    action = staticmethod(props_from_camera)


class DLTLAB_OT_load_scene(bpy.types.Operator):
    """Load a dltlab scene file: camera, targets and render settings"""

    bl_idname = "dltlab.load_scene"
    bl_label = "Load scene file"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(subtype="FILE_PATH")
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        from . import pipeline, scene as scene_mod

        try:
            sc = scene_mod.load(self.filepath)
            scene = context.scene
            cam = scene.camera if _is_camera(scene.camera) else None
            cam = pipeline.apply_scene(sc, scene, cam)
        except InputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        set_props(cam, sc)
        s = scene.dltlab
        s.scene_json = json.dumps(sc.raw)
        s.target_kind, s.target_size, s.dictionary = sc.target_kind, sc.target_size, sc.dictionary
        self.report({"INFO"}, f"loaded {sc.name}: {len(sc.points)} targets")
        return {"FINISHED"}


class DLTLAB_OT_save_scene(bpy.types.Operator):
    """Save the current Blender scene (camera, targets, render settings) as a dltlab scene file"""

    bl_idname = "dltlab.save_scene"
    bl_label = "Save scene file"

    filepath: StringProperty(subtype="FILE_PATH")
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        if not _is_camera(context.scene.camera):
            cls.poll_message_set("The scene needs a camera")
            return False
        return True

    def invoke(self, context, event):
        self.filepath = self.filepath or "scene.json"
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        from . import blender_scene_io, scene as scene_mod

        try:
            data = blender_scene_io.scene_dict_from_blender(context.scene)
            scene_mod.validate(data, "the Blender scene")
            path = Path(bpy.path.abspath(self.filepath))
            tmp = path.with_name(path.name + ".part")
            tmp.write_text(scene_mod.dumps(data))
            os.replace(tmp, path)
        except (InputError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"saved {path}")
        return {"FINISHED"}


class DLTLAB_OT_create_targets(_CameraOperator, bpy.types.Operator):
    """Create targets for the active camera: from a scene file's targets, or a grid or random
    image positions on depth levels"""

    bl_idname = "dltlab.create_targets"
    bl_label = "Create targets"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="Scene file", subtype="FILE_PATH",
                             description="Take the targets from this scene file (empty: use the generator)")

    def execute(self, context):
        from . import blender_scene_io, blender_targets, scene as scene_mod

        scene, cam = context.scene, context.active_object
        s = scene.dltlab
        if not self.filepath and not s.far > s.near:
            self.report({"ERROR"}, f"the farthest level ({s.far}) must be beyond the nearest ({s.near})")
            return {"CANCELLED"}
        try:
            scene.camera = cam
            base = json.loads(s.scene_json) if s.scene_json else {}
            if self.filepath:
                src = scene_mod.load(bpy.path.abspath(self.filepath)).raw["targets"]
                s.target_kind, s.target_size = src["kind"], src["size"]
                s.dictionary = src.get("dictionary", s.dictionary)
                points = src["points"]
            else:
                points = generate_points(cam.dltlab, s)
            data = {"name": base.get("name", scene.name or "blender-scene"),
                    "camera": blender_scene_io.camera_dict(cam, base.get("camera")),
                    "targets": {"kind": s.target_kind, "size": s.target_size, "normal": "camera", "points": points},
                    "render": base.get("render", {"engine": "CYCLES", "samples": 16, "seed": 0}),
                    "origin": list(cam.dltlab.origin)}
            if s.target_kind == "aruco":
                data["targets"]["dictionary"] = s.dictionary
            sc = scene_mod.validate(data, "generated targets")
            blender_targets.build(scene, sc, sc.eop.R_image_to_ground[:, 1])
        except InputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        s.scene_json = json.dumps(data)
        self.report({"INFO"}, f"created {len(points)} targets")
        return {"FINISHED"}


def generate_points(p, s):
    """Ground points seen by the camera of properties ``p``: image positions (a grid, or
    random), each back-projected onto one of ``s.levels`` depth levels between s.near and
    s.far along the viewing direction (levels alternate so the field is 3-D)."""
    from .core.collinearity import image_to_ground_ray
    from .core.frames import pixel_to_comparator

    iop = Iop(p.xp_mm, p.yp_mm, p.cx_mm, p.cy_mm, p.alpha)
    eop = Eop(p.X0, p.Y0, p.Z0, p.omega, p.phi, p.kappa)
    W, H = p.width_px, p.height_px
    rng = np.random.default_rng(s.seed)
    if s.generator == "GRID":
        u = np.linspace(0.1, 0.9, s.columns) * (W - 1)
        v = np.linspace(0.1, 0.9, s.rows) * (H - 1)
        uv = np.array([(a, b) for b in v for a in u])
    else:
        uv = np.column_stack([rng.uniform(0.08, 0.92, s.columns * s.rows) * (W - 1),
                              rng.uniform(0.08, 0.92, s.columns * s.rows) * (H - 1)])
    origin, d = image_to_ground_ray(pixel_to_comparator(uv, W, H, p.pixel_pitch_mm), iop, eop)
    axis = -eop.R_image_to_ground[:, 2]                  # the viewing direction
    depths = np.linspace(s.near, s.far, s.levels)
    pts = []
    for k, (ray, (i, j)) in enumerate(zip(d, np.ndindex(s.rows, s.columns))):
        depth = depths[(i + j) % s.levels]
        t = depth / float(ray @ axis)
        X = origin + t * ray
        pts.append({"id": k, "X": float(X[0]), "Y": float(X[1]), "Z": float(X[2])})
    return pts


class DLTLAB_OT_check(bpy.types.Operator):
    """Render the scene, detect the targets, recover the camera and compare it with Blender's (Esc cancels)"""

    bl_idname = "dltlab.check"
    bl_label = "Render and check"

    _timer = None
    _steps = None

    @classmethod
    def poll(cls, context):
        if not _is_camera(context.scene.camera):
            cls.poll_message_set("The scene needs a camera")
            return False
        col = context.scene.collection.children.get("dltlab targets")
        if col is None or not len(col.objects):
            cls.poll_message_set("Create or load targets first")
            return False
        return True

    def _start(self, context):
        from . import blender_scene_io, pipeline

        scene = context.scene
        sc = blender_scene_io.current_scene(scene)
        out = output_folder(scene)
        scene.dltlab.report_dir = str(out)
        self._steps = pipeline.check_steps(sc, scene, scene.camera, out)

    def _finish(self, context, rep):
        context.scene.dltlab.report_json = json.dumps(rep)
        self.report({"INFO"} if rep["pass"] else {"WARNING"},
                    f"check {'passed' if rep['pass'] else 'failed'}: detection RMS {rep['detection_rms_px']:.4f} px")

    def execute(self, context):  # blocking: what scripts and background mode get
        try:
            self._start(context)
            self._run_to_end()
        except (InputError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._finished(context)

    def _run_to_end(self):
        while True:
            try:
                next(self._steps)
            except StopIteration as done:
                self._result = done.value
                return

    def _finished(self, context):
        rep = getattr(self, "_result", None)
        if rep is None:
            self.report({"ERROR"}, "the check produced no report")
            return {"CANCELLED"}
        self._finish(context, rep)
        return {"FINISHED"}

    def invoke(self, context, event):
        if context.window is None:
            return self.execute(context)
        try:
            self._start(context)
        except (InputError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 7)
        self._n = 0
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        wm = context.window_manager
        if event.type == "ESC":
            self._steps.close()               # removes the staging folder: nothing half-written
            self._cleanup(context)
            self.report({"WARNING"}, "check cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            msg = next(self._steps)
        except StopIteration as done:
            self._result = done.value
            self._cleanup(context)
            return self._finished(context)
        except (InputError, OSError) as exc:
            self._cleanup(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._n += 1
        wm.progress_update(self._n)
        context.workspace.status_text_set(f"dltlab: {msg}")
        return {"RUNNING_MODAL"}

    def _cleanup(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)


def output_folder(scene):
    """Where the check writes: the chosen folder, else beside the .blend, else the
    extension's user folder (the only place an extension may write by itself)."""
    s = scene.dltlab
    if s.output_dir:
        return Path(bpy.path.abspath(s.output_dir))
    if bpy.data.filepath:
        return Path(bpy.data.filepath).parent / f"{Path(bpy.data.filepath).stem}_dltlab"
    try:
        return Path(bpy.utils.extension_path_user(__package__, path="reports", create=True))
    except ValueError:  # not installed as an extension (run from the source tree)
        return Path(tempfile.gettempdir()) / "dltlab-reports"


class DLTLAB_OT_show_overlay(bpy.types.Operator):
    """Open the last check's overlay (detections and magnified residuals) in an Image Editor"""

    bl_idname = "dltlab.show_overlay"
    bl_label = "Show overlay"

    @classmethod
    def poll(cls, context):
        d = context.scene.dltlab.report_dir
        if not d or not (Path(d) / "overlay.png").exists():
            cls.poll_message_set("Run a check first")
            return False
        return True

    def execute(self, context):
        path = Path(context.scene.dltlab.report_dir) / "overlay.png"
        img = bpy.data.images.load(str(path), check_existing=True)
        img.reload()
        area = context.area
        if area is not None:
            area.type = "IMAGE_EDITOR"
            area.spaces.active.image = img
        return {"FINISHED"}


# ------------------------------------------------------------------ panels
class _Panel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "dltlab"


class DLTLAB_PT_main(_Panel, bpy.types.Panel):
    bl_label = "dltlab"

    def draw(self, context):
        col = self.layout.column(align=True)
        col.operator("dltlab.load_scene", icon="FILE_FOLDER")
        col.operator("dltlab.save_scene", icon="FILE_TICK")


class _CameraPanel(_Panel):
    bl_parent_id = "DLTLAB_PT_main"

    @classmethod
    def poll(cls, context):
        return _is_camera(context.active_object)


class DLTLAB_PT_interior(_CameraPanel, bpy.types.Panel):
    bl_label = "Interior orientation"

    def draw(self, context):
        p = context.active_object.dltlab
        col = self.layout.column(align=True)
        for name in ("xp_mm", "yp_mm", "cx_mm", "cy_mm", "alpha", "width_px", "height_px", "pixel_pitch_mm"):
            col.prop(p, name)


class DLTLAB_PT_exterior(_CameraPanel, bpy.types.Panel):
    bl_label = "Exterior orientation"

    def draw(self, context):
        p = context.active_object.dltlab
        col = self.layout.column(align=True)
        for name in ("X0", "Y0", "Z0", "omega", "phi", "kappa"):
            col.prop(p, name)
        col.prop(p, "origin")
        row = self.layout.row(align=True)
        row.operator("dltlab.apply_orientation")
        row.operator("dltlab.read_orientation")


class DLTLAB_PT_targets(_Panel, bpy.types.Panel):
    bl_label = "Targets"
    bl_parent_id = "DLTLAB_PT_main"

    def draw(self, context):
        s = context.scene.dltlab
        col = self.layout.column(align=True)
        for name in ("target_kind", "target_size", "generator", "columns", "rows", "levels", "near", "far", "seed"):
            col.prop(s, name)
        if s.target_kind == "aruco":
            col.prop(s, "dictionary")
        self.layout.operator("dltlab.create_targets")


class DLTLAB_PT_check(_Panel, bpy.types.Panel):
    bl_label = "Check"
    bl_parent_id = "DLTLAB_PT_main"

    def draw(self, context):
        s = context.scene.dltlab
        self.layout.prop(s, "output_dir")
        self.layout.operator("dltlab.check", icon="RENDER_STILL")
        if not s.report_json:
            return
        rep = json.loads(s.report_json)
        box = self.layout.box()
        box.label(text=("PASS" if rep["pass"] else "FAIL") + f"   detection RMS {rep['detection_rms_px']:.4f} px",
                  icon="CHECKMARK" if rep["pass"] else "ERROR")
        grid = box.grid_flow(columns=5, even_columns=True, align=True)
        for head in ("parameter", "truth", "recovered", "error", "sigma"):
            grid.label(text=head)
        for k, r in rep["parameters"].items():
            for text in (k, f"{r['truth']:.6g}", f"{r['recovered']:.6g}", f"{r['error']:.2e}", f"{r['sigma']:.2e}"):
                grid.label(text=text)
        box.operator("dltlab.show_overlay", icon="IMAGE_DATA")


classes = (
    DLTLAB_PG_camera, DLTLAB_PG_scene,
    DLTLAB_OT_apply_orientation, DLTLAB_OT_read_orientation, DLTLAB_OT_load_scene, DLTLAB_OT_save_scene,
    DLTLAB_OT_create_targets, DLTLAB_OT_check, DLTLAB_OT_show_overlay,
    DLTLAB_PT_main, DLTLAB_PT_interior, DLTLAB_PT_exterior, DLTLAB_PT_targets, DLTLAB_PT_check,
)
_register, _unregister = bpy.utils.register_classes_factory(classes)


def register():
    _register()
    bpy.types.Object.dltlab = PointerProperty(type=DLTLAB_PG_camera)
    bpy.types.Scene.dltlab = PointerProperty(type=DLTLAB_PG_scene)


def unregister():
    del bpy.types.Scene.dltlab
    del bpy.types.Object.dltlab
    _unregister()
