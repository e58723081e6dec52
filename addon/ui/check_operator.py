"""The add-on's check: the same loop as ``dltlab check`` (``check.loop.check_steps``) on
the current Blender scene, as a timer-driven modal operator with progress and Esc; and
the overlay of the last check in an Image Editor (needs bpy)."""

import json
from pathlib import Path

import bpy

from ..blender import scene_io, targets
from ..check import loop
from ..errors import InputError, SetupError
from .output import output_folder
from .properties import is_camera


class DLTLAB_OT_check(bpy.types.Operator):
    """Render the scene, detect the targets, recover the camera and compare it with Blender's (Esc cancels)"""

    bl_idname = "dltlab.check"
    bl_label = "Render and check"

    _timer = None
    _steps = None

    @classmethod
    def poll(cls, context):
        if not is_camera(context.scene.camera):
            cls.poll_message_set("The scene needs a camera")
            return False
        col = context.scene.collection.children.get(targets.COLLECTION)
        if col is None or not len(col.objects):
            cls.poll_message_set("Create or load targets first")
            return False
        return True

    def _start(self, context):
        scene = context.scene
        sc = scene_io.current_scene(scene)
        if sc.motion:
            raise InputError(f"{sc.name}: {loop.MOTION_REFUSAL}")
        out = output_folder(scene)
        scene.dltlab.report_dir = str(out)
        self._steps = loop.check_steps(sc, scene, scene.camera, out)

    def _finish(self, context, rep):
        context.scene.dltlab.report_json = json.dumps(rep)
        if "failure" in rep:
            f = rep["failure"]
            where = Path(context.scene.dltlab.report_dir) / "failure.txt"
            self.report({"ERROR"}, f"check failed in the {f['stage']} stage: {f['error']}: {f['message']} "
                                   f"(the traceback is in {where})")
        elif "detection_rms_px" in rep:
            state = "passed" if rep["pass"] else "failed"
            self.report({"INFO"} if rep["pass"] else {"WARNING"},
                        f"check {state}: detection RMS {rep['detection_rms_px']:.4f} px")
        else:                                   # too few matches: no estimate, the report says why
            self.report({"WARNING"}, f"check failed: {'; '.join(rep['failures'])}")

    def execute(self, context):  # blocking: what scripts and background mode get
        try:
            self._start(context)
            self._run_to_end()
        except (InputError, SetupError, OSError) as exc:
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
        except (InputError, SetupError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, len(loop.STAGES))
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
        except (InputError, SetupError, OSError) as exc:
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
