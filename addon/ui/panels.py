"""The add-on's sidebar panels (3D View, tab dltlab): thin layouts over the properties
and operators (needs bpy)."""

import json

import bpy

from .properties import DIST_PROPS, is_camera

CAMERA_IOP_FIELDS = ("xp_mm", "yp_mm", "cx_mm", "cy_mm", "alpha", "width_px", "height_px", "pixel_pitch_mm")
CAMERA_EOP_FIELDS = ("X0", "Y0", "Z0", "omega", "phi", "kappa")
TARGET_FIELDS = ("target_kind", "target_size", "generator", "columns", "rows", "levels", "near", "far", "seed")


def draw_fields(layout, data, names):
    """One aligned column with a row per property; returns the column."""
    col = layout.column(align=True)
    for name in names:
        col.prop(data, name)
    return col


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
        return is_camera(context.active_object)


class DLTLAB_PT_interior(_CameraPanel, bpy.types.Panel):
    bl_label = "Interior orientation"

    def draw(self, context):
        draw_fields(self.layout, context.active_object.dltlab, CAMERA_IOP_FIELDS)
        self.layout.label(text="Lens distortion (OpenCV's coefficients)")
        draw_fields(self.layout, context.active_object.dltlab, DIST_PROPS)
        row = self.layout.row(align=True)
        row.operator("dltlab.import_calibration", icon="IMPORT")
        row.operator("dltlab.export_calibration", icon="EXPORT")


class DLTLAB_PT_exterior(_CameraPanel, bpy.types.Panel):
    bl_label = "Exterior orientation"

    def draw(self, context):
        draw_fields(self.layout, context.active_object.dltlab, CAMERA_EOP_FIELDS + ("origin",))
        row = self.layout.row(align=True)
        row.operator("dltlab.apply_orientation")
        row.operator("dltlab.read_orientation")


class DLTLAB_PT_targets(_Panel, bpy.types.Panel):
    bl_label = "Targets"
    bl_parent_id = "DLTLAB_PT_main"

    def draw(self, context):
        s = context.scene.dltlab
        col = draw_fields(self.layout, s, TARGET_FIELDS)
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
        rms = f"   detection RMS {rep['detection_rms_px']:.4f} px" if "detection_rms_px" in rep else ""
        box.label(text=("PASS" if rep["pass"] else "FAIL") + rms, icon="CHECKMARK" if rep["pass"] else "ERROR")
        if "failure" in rep:
            f = rep["failure"]
            box.label(text=f"{f['stage']} failed: {f['error']}: {f['message']}")
        elif "detection_rms_px" not in rep:
            box.label(text="; ".join(rep["failures"]))
        grid = box.grid_flow(columns=5, even_columns=True, align=True)
        for head in ("parameter", "truth", "recovered", "error", "sigma"):
            grid.label(text=head)
        for k, r in rep["parameters"].items():
            for text in (k, f"{r['truth']:.6g}", f"{r['recovered']:.6g}", f"{r['error']:.2e}", f"{r['sigma']:.2e}"):
                grid.label(text=text)
        box.operator("dltlab.show_overlay", icon="IMAGE_DATA")
