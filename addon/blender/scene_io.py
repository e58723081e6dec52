"""The current Blender scene as a scene file (needs bpy): what ``Save scene`` writes.

Blender keeps object transforms and float properties in float32. So that loading a scene
file and saving it again gives the same content, each value of the scene file loaded
into Blender (``Scene.dltlab.scene_json``) is kept wherever Blender's float32 copy still
equals it, and replaced by Blender's value where the user changed something.
"""

import json
import math

import numpy as np

from ..errors import InputError
from ..scene_file import DISTORTION_NAMES, ENGINES, sampling, validate
from .targets import COLLECTION


def _keep(old, new):
    """``old`` (the file's float64) if Blender's float32 ``new`` is its rounding, else ``new``."""
    if old is not None and np.float32(old) == np.float32(new):
        return old
    return float(new)


def camera_dict(cam_obj, base=None):
    """The scene file's ``camera`` object from a camera's dltlab properties."""
    p = cam_obj.dltlab
    b = dict(base or {})
    out = {"xp_mm": _keep(b.get("xp_mm"), p.xp_mm), "yp_mm": _keep(b.get("yp_mm"), p.yp_mm),
           "cx_mm": _keep(b.get("cx_mm"), p.cx_mm), "cy_mm": _keep(b.get("cy_mm"), p.cy_mm),
           "alpha_rad": _keep(b.get("alpha_rad"), p.alpha),
           "X0": _keep(b.get("X0"), p.X0), "Y0": _keep(b.get("Y0"), p.Y0), "Z0": _keep(b.get("Z0"), p.Z0)}
    for name in ("omega", "phi", "kappa"):
        old = b.get(f"{name}_deg")
        rad = getattr(p, name)
        keep = old is not None and np.float32(math.radians(old)) == np.float32(rad)
        out[f"{name}_deg"] = old if keep else math.degrees(rad)
    out.update(width_px=int(p.width_px), height_px=int(p.height_px),
               pixel_pitch_mm=_keep(b.get("pixel_pitch_mm"), p.pixel_pitch_mm))
    # what Blender's camera properties do not hold: the loaded file's sensor, lens and motion
    for k in ("model", "sensor", "aperture", "motion"):
        if k in b:
            out[k] = b[k]
    old = b.get("distortion", {})
    dist = {k: _keep(old.get(k), getattr(p, k)) for k in DISTORTION_NAMES}
    if any(dist.values()):
        out["distortion"] = {k: v for k, v in dist.items() if v}
    return out


def scene_dict_from_blender(scene):
    """The current Blender scene (its camera, the dltlab targets, render settings) as a
    scene dict; InputError if something the scene file needs is missing."""
    cam = scene.camera
    if cam is None or cam.type != "CAMERA":
        raise InputError("the scene has no camera")
    s = scene.dltlab
    base = json.loads(s.scene_json) if s.scene_json else {}
    origin = base.get("origin")
    cam_origin = np.array(cam.dltlab.origin, dtype=float)
    if origin is None or np.any(np.float32(origin) != np.float32(cam_origin)):
        origin = cam_origin.tolist()
    col = scene.collection.children.get(COLLECTION)
    base_targets = base.get("targets", {})
    if base_targets.get("kind") == "charuco":
        # boards are not edited in Blender: the loaded file's boards are the scene's
        if col is None or not any("dltlab_board" in o for o in col.objects):
            raise InputError(f"the scene has no ChArUco boards (collection {COLLECTION!r})")
        return _scene_dict(scene, base, cam, origin, dict(base_targets))
    objs = [] if col is None else sorted((o for o in col.objects if "dltlab_id" in o), key=lambda o: o["dltlab_id"])
    if not objs:
        raise InputError(f"the scene has no targets (collection {COLLECTION!r})")
    old_pts = {p["id"]: p for p in base.get("targets", {}).get("points", [])}
    points = []
    for o in objs:
        pid = int(o["dltlab_id"])
        loc = np.array(o.matrix_world.translation, dtype=float)
        old = old_pts.get(pid)
        if old is not None and np.all(np.float32(np.array([old["X"], old["Y"], old["Z"]]) - np.array(origin))
                                      == np.float32(loc)):
            points.append(dict(old))
        else:
            X, Y, Z = (loc + np.array(origin)).tolist()
            points.append({"id": pid, "X": X, "Y": Y, "Z": Z})
    targets = {"kind": s.target_kind, "size": _keep(base.get("targets", {}).get("size"), s.target_size),
               "normal": base.get("targets", {}).get("normal", "camera"), "points": points}
    if s.target_kind == "aruco":
        targets["dictionary"] = s.dictionary
    if "material" in base.get("targets", {}):
        targets["material"] = base["targets"]["material"]
    return _scene_dict(scene, base, cam, origin, targets)


def _sampling_dict(scene, engine, base_render):
    """The render block's sampling keys: the scene file's own where Blender's settings are
    still what they mean (a file that gave none keeps giving none, and so the defaults),
    else the settings as Blender has them (its threshold is float32: 6 digits kept)."""
    keys = ("samples", "adaptive_threshold", "min_samples")
    own = {k: base_render[k] for k in keys if k in base_render}
    if engine != "CYCLES":
        return own
    c = scene.cycles
    now = {"samples": int(c.samples), "adaptive_threshold": float(f"{c.adaptive_threshold:.6g}")
           if c.use_adaptive_sampling else 0.0, "min_samples": int(c.adaptive_min_samples)
           if c.use_adaptive_sampling else 0}
    meant = sampling(base_render)
    if all(abs(now[k] - meant[k]) <= 1e-9 * max(1.0, abs(meant[k])) for k in keys):
        return own
    if now["adaptive_threshold"] == 0:
        return {"samples": now["samples"]}
    return now


def _scene_dict(scene, base, cam, origin, targets):
    r = scene.render
    engine = r.engine if r.engine in ENGINES else "CYCLES"
    base_render = base.get("render", {})
    render = {"engine": engine, "seed": int(scene.cycles.seed)}
    render.update(_sampling_dict(scene, engine, base_render))
    if "threads" in base_render:
        render["threads"] = base_render["threads"]
    out = {"name": base.get("name", scene.name or "blender-scene")}
    if "description" in base:
        out["description"] = base["description"]
    out.update(camera=camera_dict(cam, base.get("camera")), targets=targets, render=render, origin=origin)
    for k in ("approximate", "tolerances", "light"):
        if k in base:
            out[k] = base[k]
    return out


def current_scene(scene):
    """The current Blender scene as a validated ``scene_file.Scene``."""
    return validate(scene_dict_from_blender(scene), f"Blender scene {scene.name!r}")
