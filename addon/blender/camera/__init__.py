"""The Blender camera <-> the seed's IOP/EOP (needs bpy).

Frames: Blender's camera looks down its local -Z with +Y up, [+x, +y, +z] == [right, up,
backward], the seed's image frame (``dltlab.core``). The pose (``pose``) is shared by both
cameras; the interior orientation goes through Blender's native perspective camera
(``native``) or, where that cannot show it (alpha != 0, ``scene_file.resolve_camera_model``),
through the Cycles custom OSL camera (``osl``). This module chooses between them; neither
imports the other. Both render ``camera.aperture``, the thin lens of ``dltlab.lens``, from
Blender's depth-of-field settings (``set_dof``, ``read_aperture``).
"""

import json

from ...core import Eop, Iop
from ...core.distortion import Distortion
from ...errors import InputError
from ...scene_file import resolve_camera_model
from . import native, osl
from .pose import clip_to, new_camera, read_pose, set_pose, world_to_camera_view_px

__all__ = ["KEEP_DOF", "place", "read_camera", "read_distortion", "read_aperture", "set_dof", "describe", "clip_to",
           "new_camera", "read_pose", "set_pose", "world_to_camera_view_px"]


KEEP_DOF = object()   # ``place``'s default aperture: the camera's depth of field as it is


def place(cam_obj, scene, iop: Iop, eop: Eop, width_px, height_px, pitch_mm, origin, model="auto",
          dist: Distortion | None = None, aperture=KEEP_DOF) -> str:
    """Set ``cam_obj`` and the render resolution to the camera, with the lens distortion
    ``dist`` (None: none) and the thin lens ``aperture`` (``camera.aperture``: f_number,
    focus_distance; None: a pinhole, depth of field off; KEEP_DOF: Blender's depth of field
    as the camera has it, which the OSL camera then renders too, as a caller that only
    changes the IOP needs); returns the model used ('native' or 'custom'). The custom
    camera and depth of field render only in Cycles: choosing the engine is the caller's
    (``build.apply_scene``, the add-on)."""
    model = resolve_camera_model(iop, model, dist)
    keep = aperture is KEEP_DOF
    thin_lens = cam_obj.data.dof.use_dof if keep else aperture is not None
    if model == "custom":
        osl.place(cam_obj, scene, iop, width_px, height_px, pitch_mm, dist, thin_lens=thin_lens)
    else:
        native.place(cam_obj, scene, iop, width_px, height_px, pitch_mm)
    if not keep:
        set_dof(cam_obj, aperture)
    set_pose(cam_obj, eop, origin)
    return model


def set_dof(cam_obj, aperture: dict | None):
    """Blender's depth of field for ``camera.aperture`` (None: off, so that a camera that had
    it renders the pinhole a scene without the key declares): a round aperture
    (blades 0, ratio 1) of ``f_number``, focused at ``focus_distance`` Blender units, with no
    focus object (Cycles would take that object's depth instead)."""
    dof = cam_obj.data.dof
    dof.use_dof = aperture is not None
    if aperture is None:
        return
    dof.focus_object = None
    dof.focus_distance = float(aperture["focus_distance"])
    dof.aperture_fstop = float(aperture["f_number"])
    dof.aperture_blades = 0
    dof.aperture_ratio = 1.0
    dof.aperture_rotation = 0.0


def read_aperture(cam_obj) -> dict | None:
    """The thin lens the camera renders, for the truth (None: a pinhole): f_number and
    focus_distance (ground units along the optical axis) as Blender stores them (float32),
    and aperture_diameter, ground units, as Cycles computes it for this camera
    (``native.aperture_diameter``, ``osl.aperture_diameter``). Depth of field that is not
    ``dltlab.lens``'s round thin lens (blades, an anamorphic ratio, a focus object) is
    InputError; so is our custom camera's pinhole shader with depth of field on, or a
    focus distance of 0 (Cycles would render it, but not as a thin lens)."""
    dof = cam_obj.data.dof
    if not dof.use_dof:
        return None
    if dof.aperture_blades != 0 or dof.aperture_ratio != 1.0 or dof.focus_object is not None:
        raise InputError(f"camera {cam_obj.name!r}: depth of field with {dof.aperture_blades} blades, aperture "
                         f"ratio {dof.aperture_ratio:g}{' and a focus object' if dof.focus_object else ''}; "
                         "dltlab's thin lens is round (blades 0, ratio 1) and focused at a distance")
    if not dof.focus_distance > 0:
        raise InputError(f"camera {cam_obj.name!r}: depth of field focused at {dof.focus_distance:g}; "
                         "dltlab's thin lens needs a focus distance > 0")
    if cam_obj.data.type == "CUSTOM":
        diameter = osl.aperture_diameter(cam_obj)
        if diameter is None:
            raise InputError(f"camera {cam_obj.name!r}: depth of field is on, but its custom shader is dltlab's "
                             "pinhole camera, which ignores it; place the camera with camera.aperture")
    else:
        diameter = native.aperture_diameter(cam_obj)
    return {"f_number": float(dof.aperture_fstop), "focus_distance": float(dof.focus_distance),
            "aperture_diameter": float(diameter)}


def read_distortion(cam_obj) -> Distortion | None:
    """The camera's lens distortion (None: none; the native camera has none)."""
    return osl.read_distortion(cam_obj) if cam_obj.data.type == "CUSTOM" else None


def read_camera(cam_obj, scene, pitch_mm, origin):
    """(Iop, Eop, model) of a Blender camera, native or custom, in the seed's terms."""
    if cam_obj.data.type == "CUSTOM":
        iop, model = osl.read_iop(cam_obj, scene, pitch_mm), "custom"
    else:
        iop, model = native.read_iop(cam_obj, scene, pitch_mm), "native"
    return iop, read_pose(cam_obj, origin), model


def describe(cam_obj, scene) -> dict:
    """The camera's own Blender parameters, as JSON values (dataset ground truth)."""
    c = cam_obj.data
    r = scene.render
    out = {"type": c.type, "lens_mm": c.lens, "sensor_fit": c.sensor_fit, "sensor_width_mm": c.sensor_width,
           "sensor_height_mm": c.sensor_height, "shift_x": c.shift_x, "shift_y": c.shift_y,
           "pixel_aspect_x": r.pixel_aspect_x, "pixel_aspect_y": r.pixel_aspect_y,
           "resolution": [r.resolution_x, r.resolution_y], "rotation_mode": cam_obj.rotation_mode,
           "rotation_euler_rad": list(cam_obj.rotation_euler), "location_local": list(cam_obj.location)}
    if c.type == "CUSTOM":
        out["custom_shader_params"] = osl.shader_params(cam_obj)
    if c.dof.use_dof:                # only then: a pinhole camera's description is as before
        out["dof"] = {"focus_distance": c.dof.focus_distance, "aperture_fstop": c.dof.aperture_fstop,
                      "aperture_blades": c.dof.aperture_blades, "aperture_ratio": c.dof.aperture_ratio}
    return json.loads(json.dumps(out))
