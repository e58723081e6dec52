"""Scene files: one experiment for the Blender check, validated with JSON Schema.

A scene (``scenes/*.json``) holds the camera in the seed's DLT model, the targets and the
render settings. Camera fields: cx_mm, cy_mm, alpha_rad, xp_mm, yp_mm in comparator
millimetres; X0, Y0, Z0 in ground units (metres); omega/phi/kappa in degrees; the pixel
grid is the comparator: pixel (u right, v down, first pixel centre at 0) is at
x = (u - (W-1)/2) * pitch, y = ((H-1)/2 - v) * pitch (``dltlab.core.frames``).

This module is pure (no bpy): scripts and tests use it directly. Every problem becomes
one InputError line naming the field.

Which Blender camera shows a scene's camera is decided here, once
(``resolve_camera_model``): Blender's native camera has no skew, so alpha != 0 needs the
Cycles custom (OSL) camera.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import boards
from .core import Eop, Iop
from .core.distortion import NAMES as DISTORTION_NAMES
from .core.distortion import Distortion, check_no_fold
from .core.dlt import PLANARITY_TOL
from .core.frames import project_to_pixels
from .errors import InputError

ENGINES = ("CYCLES", "BLENDER_WORKBENCH")
TARGET_KINDS = ("disc", "aruco", "charuco")
CAMERA_MODELS = ("auto", "native", "custom")
CUSTOM_CAMERA_ENGINE = "CYCLES"     # the only engine that runs Blender's custom (OSL) camera
DEFAULT_DICTIONARY = "DICT_4X4_250"
# Defaults of the optional blocks (docs/check.md, "Scene files").
# The render's sampling when a scene gives neither samples nor a threshold: Cycles' adaptive
# sampling, the fastest setting that benchmarks/render_efficiency.py finds as accurate as 64
# fixed samples on every shipped scene (docs/benchmarks/check.md, "Render settings"; a threshold of 0.01 with at
# most 64 samples was faster but less accurate on seed-exp1's discs).
DEFAULT_SAMPLES = 128
DEFAULT_ADAPTIVE_THRESHOLD = 0.005
DEFAULT_MIN_SAMPLES = 4
DEFAULT_FIXED_SAMPLES = 16          # adaptive sampling turned off (threshold 0) and no samples given
DEFAULT_APPROX_ANGLE_DEG = 0.5      # approximate orientation: each angle off by this much
DEFAULT_APPROX_POSITION_FRACTION = 0.01  # ... and the centre by this share of the object distance
DEFAULT_SIGMA_FACTOR = 4.0          # pass: every |error| <= this many predicted sigmas
DEFAULT_DETECTION_RMS_PX = 0.05     # pass: detection RMS against the true projection
MIN_VISIBLE = 6                     # the 11-parameter DLT needs 6 points


def resolve_camera_model(iop: Iop, requested: str = "auto", dist: Distortion | None = None) -> str:
    """'native' or 'custom': the Blender camera that shows ``iop`` (and the lens
    distortion ``dist``). Blender's native camera has no skew and no distortion, so
    alpha != 0 or a distortion needs the Cycles custom (OSL) camera; 'auto' takes the
    native one wherever it applies. InputError for 'native' with either."""
    if requested not in CAMERA_MODELS:
        raise InputError(f"camera.model must be one of {CAMERA_MODELS}; got {requested!r}")
    distorted = dist is not None and not dist.is_zero
    if requested == "native" and iop.alpha != 0.0:
        raise InputError(f"camera.model: Blender's native camera has no skew; alpha = {iop.alpha} "
                         "needs the custom camera (model 'custom' or 'auto')")
    if requested == "native" and distorted:
        raise InputError("camera.model: Blender's native camera has no lens distortion; camera.distortion "
                         "needs the custom camera (model 'custom' or 'auto')")
    if requested == "custom" or iop.alpha != 0.0 or distorted:
        return "custom"
    return "native"

_NUM = {"type": "number"}
_POS = {"type": "number", "exclusiveMinimum": 0}
_VEC3 = {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3}
BOARD_KEYS = ("squares_x", "squares_y", "square", "marker", "pose")
_BOARD = {
    "type": "object", "additionalProperties": False, "required": list(BOARD_KEYS),
    "description": "a ChArUco board, OpenCV's CharucoBoard (``boards``)",
    "properties": {
        "squares_x": {"type": "integer", "minimum": 3, "maximum": 100},
        "squares_y": {"type": "integer", "minimum": 3, "maximum": 100},
        "square": _POS, "marker": _POS,
        "pose": {"type": "object", "additionalProperties": False,
                 "required": ["X", "Y", "Z", "omega_deg", "phi_deg", "kappa_deg"],
                 "properties": {k: _NUM for k in ("X", "Y", "Z", "omega_deg", "phi_deg", "kappa_deg")}},
    },
}

# Images as a real camera takes them (docs/check.md, "Scene files"): every block optional
# and off by default, so a scene without them renders byte for byte as before.
SENSOR = {
    "type": "object", "additionalProperties": False, "required": ["full_well_e", "read_noise_e", "bit_depth"],
    "description": "the sensor after the render, in linear light (``sensor``): full white is full_well_e "
                   "electrons, then photon shot noise, Gaussian read noise and quantisation to bit_depth, seeded",
    "properties": {"full_well_e": {"type": "number", "exclusiveMinimum": 0, "maximum": 1e7},
                   "read_noise_e": {"type": "number", "minimum": 0, "maximum": 1e5},
                   "bit_depth": {"enum": [8, 12, 16]},
                   "seed": {"type": "integer", "minimum": 0}},
}
APERTURE = {
    "type": "object", "additionalProperties": False, "required": ["f_number", "focus_distance"],
    "description": "a thin lens: the f-number and the distance in focus (ground units, along the optical "
                   "axis); the truth stays the chief ray's projection",
    "properties": {"f_number": {"type": "number", "exclusiveMinimum": 0},
                   "focus_distance": {"type": "number", "exclusiveMinimum": 0}},
}
MOTION = {
    "type": "object", "additionalProperties": False, "required": ["exposure_s"],
    "description": "the camera moving linearly through the exposure (ground units per second, degrees of "
                   "omega, phi, kappa per second), rows read top to bottom over readout_s (0: a global shutter)",
    "properties": {"velocity": _VEC3, "angular_velocity_deg_s": _VEC3,
                   "exposure_s": {"type": "number", "exclusiveMinimum": 0, "maximum": 10},
                   "readout_s": {"type": "number", "minimum": 0, "maximum": 10}},
}
MATERIALS = ("emissive", "printed")
_MATERIAL = {"enum": list(MATERIALS),
             "description": "emissive (default: white on the black world) or printed (diffuse prints on a "
                            "textured background plane under the scene's light)"}
LIGHT = {
    "type": "object", "additionalProperties": False, "required": ["kind"],
    "description": "the light of printed targets: a sun or an area light, its direction drawn from seed",
    "properties": {"kind": {"enum": ["sun", "area"]}, "seed": {"type": "integer", "minimum": 0},
                   "strength": {"type": "number", "exclusiveMinimum": 0}},
}

SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "dltlab scene",
    "type": "object",
    "additionalProperties": False,
    "required": ["name", "camera", "targets", "render"],
    "properties": {
        "name": {"type": "string", "minLength": 1},
        "description": {"type": "string"},
        "camera": {
            "type": "object",
            "additionalProperties": False,
            "required": ["xp_mm", "yp_mm", "cx_mm", "cy_mm", "alpha_rad", "X0", "Y0", "Z0",
                         "omega_deg", "phi_deg", "kappa_deg", "width_px", "height_px", "pixel_pitch_mm"],
            "properties": {
                "xp_mm": _NUM, "yp_mm": _NUM, "cx_mm": _POS, "cy_mm": _POS, "alpha_rad": _NUM,
                "X0": _NUM, "Y0": _NUM, "Z0": _NUM,
                "omega_deg": _NUM, "phi_deg": _NUM, "kappa_deg": _NUM,
                "width_px": {"type": "integer", "minimum": 1, "maximum": 16384},
                "height_px": {"type": "integer", "minimum": 1, "maximum": 16384},
                "pixel_pitch_mm": _POS,
                "model": {"enum": list(CAMERA_MODELS),
                          "description": "Blender camera: native where it can represent the camera (auto)"},
                "distortion": {"type": "object", "additionalProperties": False,
                               "properties": {k: _NUM for k in DISTORTION_NAMES},
                               "description": "Brown-Conrady coefficients in OpenCV's meaning and "
                                              "order (dltlab.core.distortion); missing ones are 0"},
                "sensor": SENSOR,
                "aperture": APERTURE,
                "motion": MOTION,
            },
        },
        "targets": {
            "type": "object",
            "required": ["kind"],
            "properties": {"kind": {"enum": list(TARGET_KINDS)}},
            "if": {"properties": {"kind": {"const": "charuco"}}},
            "then": {
                "additionalProperties": False,
                "required": ["kind", "dictionary"],
                "oneOf": [{"required": ["boards"]}, {"required": list(BOARD_KEYS)}],
                "properties": {"kind": {"const": "charuco"}, "dictionary": {"type": "string", "pattern": "^DICT_"},
                               "boards": {"type": "array", "minItems": 1, "items": _BOARD},
                               "material": _MATERIAL, **_BOARD["properties"]},
            },
            "else": {
                "additionalProperties": False,
                "required": ["kind", "size", "points"],
                "properties": {
                    "kind": {"enum": ["disc", "aruco"]},
                    "size": {**_POS, "description": "disc diameter or marker side, ground units"},
                    "normal": {"oneOf": [{"const": "camera"}, _VEC3],
                               "description": "'camera' (face the perspective centre) or a ground vector"},
                    "dictionary": {"type": "string", "pattern": "^DICT_"},
                    "material": _MATERIAL,
                    "points": {
                        "type": "array", "minItems": 6,
                        "items": {
                            "type": "object", "additionalProperties": False,
                            "required": ["id", "X", "Y", "Z"],
                            "properties": {"id": {"type": "integer", "minimum": 0},
                                           "X": _NUM, "Y": _NUM, "Z": _NUM, "normal": _VEC3},
                        },
                    },
                },
            },
        },
        "render": {
            "type": "object",
            "additionalProperties": False,
            "required": ["engine", "seed"],
            "properties": {
                "engine": {"enum": list(ENGINES)},
                "samples": {"type": "integer", "minimum": 1, "maximum": 65536,
                            "description": "Cycles' samples per pixel; with adaptive sampling, the most"},
                "adaptive_threshold": {"type": "number", "minimum": 0, "maximum": 1,
                                       "description": "Cycles' adaptive-sampling noise threshold; 0: off (default)"},
                "min_samples": {"type": "integer", "minimum": 0, "maximum": 65536,
                                "description": "adaptive sampling's least samples per pixel (0: Cycles chooses)"},
                "seed": {"type": "integer", "minimum": 0},
                "threads": {"type": "integer", "minimum": 0},
            },
        },
        "light": LIGHT,
        "origin": {**_VEC3, "description": "local origin subtracted before Blender (default: target centroid)"},
        "approximate": {
            "type": "object", "additionalProperties": False,
            "description": "how far the approximate orientation used for disc correspondence is from the declared one",
            "properties": {"angle_deg": {"type": "number", "minimum": 0},
                           "position": {"type": "number", "minimum": 0},
                           "focal_fraction": {"type": "number", "minimum": 0, "maximum": 0.5},
                           "seed": {"type": "integer", "minimum": 0}},
        },
        "tolerances": {
            "type": "object", "additionalProperties": False,
            "properties": {"sigma_factor": _POS, "detection_rms_px": _POS},
        },
    },
}
_VALIDATORS = {}    # made on first use: importing this module needs no jsonschema


def validator(schema):
    """The JSON Schema validator of ``schema`` (this module's, or a rig file's), made once."""
    v = _VALIDATORS.get(id(schema))
    if v is None:
        import jsonschema

        v = _VALIDATORS[id(schema)] = jsonschema.Draft202012Validator(schema)
    return v


@dataclass
class Scene:
    name: str
    iop: Iop                      # mm
    eop: Eop                      # ground units, radians
    width_px: int
    height_px: int
    pitch_mm: float
    camera_model: str             # auto | native | custom
    target_kind: str
    target_size: float
    target_normal: object         # "camera" or (3,) array
    dictionary: str
    ids: list
    points: np.ndarray            # (N, 3) ground
    point_normals: list           # per point: None or (3,) array
    engine: str
    samples: int                  # with adaptive sampling, the most
    seed: int
    threads: int
    origin: np.ndarray            # (3,) local origin
    approx_angle_deg: float
    approx_position: float
    approx_seed: int
    approx_focal_fraction: float
    sigma_factor: float
    detection_rms_px: float
    boards: list = field(default_factory=list)   # ChArUco boards, laid out (``boards.layout``)
    planar: bool = False                          # all targets on one plane (a single board)
    dist: Distortion | None = None                # lens distortion (OpenCV's meaning); None: none
    adaptive_threshold: float = 0.0               # Cycles' adaptive sampling: noise threshold, 0 = off
    min_samples: int = 0                          # ... and its least samples per pixel (0: Cycles chooses)
    sensor: dict | None = None                    # camera.sensor (``sensor``); None: the ideal render
    aperture: dict | None = None                  # camera.aperture: {f_number, focus_distance}; None: a pinhole
    motion: dict | None = None                    # camera.motion, defaults filled (``motion``); None: still
    material: str = "emissive"                    # targets.material
    light: dict | None = None                     # the light of printed targets, defaults filled
    raw: dict = field(repr=False, default_factory=dict)

    @property
    def blender_camera(self) -> str:
        """'native' or 'custom' (``resolve_camera_model``)."""
        return resolve_camera_model(self.iop, self.camera_model, self.dist)

    def target_normals(self) -> np.ndarray:
        """(N, 3) ground normals of the targets: a point's own, else the scene's vector,
        else ("camera") towards the declared perspective centre."""
        out = np.empty_like(self.points)
        for k, (P, n) in enumerate(zip(self.points, self.point_normals)):
            if n is None:
                n = self.eop.centre - P if isinstance(self.target_normal, str) else self.target_normal
            out[k] = n
        return out


def _where(err):
    path = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err.absolute_path).lstrip(".")
    return path or "scene"


def validate(data, source="scene"):
    """Validate a parsed scene dict; returns a Scene or raises InputError (one line)."""
    import jsonschema

    errors = sorted(validator(SCHEMA).iter_errors(data), key=lambda e: (list(e.absolute_path), e.message))
    if errors:
        err = jsonschema.exceptions.best_match(errors)
        raise InputError(f"{source}: {_where(err)}: {err.message}")
    cam, tg, rd = data["camera"], data["targets"], data["render"]
    ids, pts, point_normals, board_list, planar = target_points(tg, source)
    normal = tg.get("normal", "camera")
    iop = Iop(cam["xp_mm"], cam["yp_mm"], cam["cx_mm"], cam["cy_mm"], cam["alpha_rad"])
    eop = Eop.from_degrees(cam["X0"], cam["Y0"], cam["Z0"], cam["omega_deg"], cam["phi_deg"], cam["kappa_deg"])
    dist = _distortion(cam, iop, source)
    if tg["kind"] == "aruco":
        _check_dictionary(tg.get("dictionary", DEFAULT_DICTIONARY), ids, source)
    elif tg["kind"] == "charuco":
        last = board_list[-1]
        _check_dictionary(tg["dictionary"], [last["first_marker_id"] + boards.marker_count(last) - 1], source,
                          what="the boards' markers")
    origin = np.array(data.get("origin", pts.mean(0).round(0).tolist()), dtype=float)
    ap, tol = data.get("approximate", {}), data.get("tolerances", {})
    scene = Scene(
        name=data["name"], iop=iop, eop=eop, width_px=cam["width_px"], height_px=cam["height_px"],
        pitch_mm=float(cam["pixel_pitch_mm"]), camera_model=cam.get("model", "auto"),
        target_kind=tg["kind"], target_size=float(tg["size"] if "size" in tg else board_list[0]["square"]),
        target_normal=normal if normal == "camera" else np.array(normal, float),
        dictionary=tg.get("dictionary", DEFAULT_DICTIONARY), ids=ids, points=pts,
        point_normals=point_normals, boards=board_list, planar=planar, dist=dist,
        engine=rd["engine"], seed=rd["seed"], threads=rd.get("threads", 0), **sampling(rd),
        origin=origin, approx_angle_deg=float(ap.get("angle_deg", DEFAULT_APPROX_ANGLE_DEG)),
        approx_position=float(ap.get("position", DEFAULT_APPROX_POSITION_FRACTION
                                     * float(np.linalg.norm(eop.centre - pts.mean(0))))),
        approx_seed=int(ap.get("seed", 0)),
        approx_focal_fraction=float(ap.get("focal_fraction", 0.0)),
        sigma_factor=float(tol.get("sigma_factor", DEFAULT_SIGMA_FACTOR)),
        detection_rms_px=float(tol.get("detection_rms_px", DEFAULT_DETECTION_RMS_PX)), raw=data,
        **_imaging(data, source))
    _check_visibility(scene, source)
    zero = np.flatnonzero(np.linalg.norm(scene.target_normals(), axis=1) == 0)
    if len(zero):
        k = int(zero[0])
        raise InputError(f"{source}: targets.points[{k}]: the target sits at the perspective centre")
    try:
        model = resolve_camera_model(scene.iop, scene.camera_model, scene.dist)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    if model == "custom" and scene.engine != CUSTOM_CAMERA_ENGINE:
        raise InputError(f"{source}: render.engine: the camera needs Blender's custom OSL camera (alpha != 0, "
                         f"a distortion or model 'custom'), which only {CUSTOM_CAMERA_ENGINE} renders; "
                         f"got {scene.engine}")
    return scene


DEFAULT_SENSOR_SEED = 0
DEFAULT_LIGHT = {"kind": "sun", "seed": 0, "strength": 3.0}


def _imaging(data, source):
    """The Scene fields of the camera's sensor, aperture and motion and of the targets'
    material and light, defaults filled; InputError for what the engine cannot render."""
    cam, tg, rd = data["camera"], data["targets"], data["render"]
    out = {"material": tg.get("material", "emissive")}
    if "sensor" in cam:
        out["sensor"] = {"seed": DEFAULT_SENSOR_SEED, **cam["sensor"]}
    if "aperture" in cam:
        out["aperture"] = dict(cam["aperture"])
    if "motion" in cam:
        m = cam["motion"]
        out["motion"] = {"velocity": [0.0, 0.0, 0.0], "angular_velocity_deg_s": [0.0, 0.0, 0.0], "readout_s": 0.0,
                         **m}
    if "light" in data and out["material"] != "printed":
        raise InputError(f"{source}: light: a light is for printed targets (targets.material 'printed'); "
                         "emissive targets need none")
    if out["material"] == "printed":
        out["light"] = {**DEFAULT_LIGHT, **data.get("light", {})}
    if rd["engine"] != "CYCLES":
        for key, what in (("aperture", "camera.aperture"), ("motion", "camera.motion")):
            if key in out:
                raise InputError(f"{source}: {what}: {rd['engine']} renders neither depth of field nor motion "
                                 "blur; use CYCLES")
        if out["material"] == "printed":
            raise InputError(f"{source}: targets.material: printed targets need Cycles' light transport; "
                             f"{rd['engine']} shades flat; use CYCLES")
    return out


def target_points(tg, source, where="targets"):
    """A schema-valid targets block's (ids, points (N, 3), per-point normals, ChArUco
    boards laid out, planar); InputError (one line, naming ``where``) for duplicate ids,
    bad boards, zero normals, a collinear field, or a coplanar one that is not a board."""
    board_list = []
    if tg["kind"] == "charuco":
        board_list = boards.layout(tg.get("boards") or [{k: tg[k] for k in BOARD_KEYS}])
        for k, b in enumerate(board_list):
            if not b["marker"] < b["square"]:
                raise InputError(f"{source}: {where}.boards[{k}]: the marker ({b['marker']}) must be smaller "
                                 f"than the square ({b['square']})")
        ids, pts, board_normals = boards.targets(board_list)
        point_normals = list(board_normals)
    else:
        ids = [p["id"] for p in tg["points"]]
        pts = np.array([[p["X"], p["Y"], p["Z"]] for p in tg["points"]], dtype=float)
        point_normals = [np.array(p["normal"], float) if "normal" in p else None for p in tg["points"]]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise InputError(f"{source}: {where}.points: duplicate id(s) {dup}")
    sv = np.linalg.svd(pts - pts.mean(0), compute_uv=False)
    if sv[1] <= PLANARITY_TOL * sv[0]:
        raise InputError(f"{source}: {where}.points: the targets are collinear; the DLT needs a 3-D field")
    planar = bool(sv[2] <= PLANARITY_TOL * sv[0])
    if planar and tg["kind"] != "charuco":
        raise InputError(f"{source}: {where}.points: the targets are coplanar; the 11-parameter DLT "
                         "is singular for a planar field")
    normal = tg.get("normal", "camera")
    for w, n in [(f"{where}.normal", normal)] + [(f"{where}.points[{k}].normal", p.get("normal"))
                                                 for k, p in enumerate(tg.get("points", []))]:
        if isinstance(n, list) and not np.linalg.norm(n) > 0:
            raise InputError(f"{source}: {w}: a normal must not be the zero vector")
    return ids, pts, point_normals, board_list, planar


def _distortion(cam, iop, source):
    """The camera block's distortion (None without one, or with all coefficients 0);
    coefficients that fold the image over inside the frame are bad input."""
    if "distortion" not in cam:
        return None
    dist = Distortion(**{k: float(v) for k, v in cam["distortion"].items()})
    if dist.is_zero:
        return None
    p = float(cam["pixel_pitch_mm"])
    try:
        # the frame's outer pixel edges, about the image-frame origin (``frames``)
        check_no_fold(dist, iop, cam["width_px"] * p / 2, cam["height_px"] * p / 2)
    except InputError as exc:
        raise InputError(f"{source}: camera.distortion: {exc}") from None
    return dist


def _check_dictionary(name, ids, source, what="targets.points: id"):
    import cv2

    if not hasattr(cv2.aruco, name):
        raise InputError(f"{source}: targets.dictionary: unknown ArUco dictionary {name!r}")
    size = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)).bytesList.shape[0]
    if max(ids) >= size:
        raise InputError(f"{source}: {what} {max(ids)} is outside {name} (ids 0..{size - 1})")


def visible(scene: Scene, iop: Iop = None, eop: Eop = None) -> np.ndarray:
    """(N,) bool: which targets the camera (default: the scene's) sees in its frame."""
    iop = scene.iop if iop is None else iop
    eop = scene.eop if eop is None else eop
    return project_to_pixels(scene.points, iop, eop, scene.width_px, scene.height_px, scene.pitch_mm,
                             scene.dist).visible


def _check_visibility(scene, source):
    inside = visible(scene)
    if not inside.any():
        raise InputError(f"{source}: camera: the camera sees none of the {len(scene.points)} targets")
    if inside.sum() < MIN_VISIBLE:
        raise InputError(f"{source}: camera: the camera sees only {int(inside.sum())} targets; "
                         f"the DLT needs {MIN_VISIBLE}")


def read_json(path, kind="scene"):
    """The parsed JSON of a scene file (or a camera block, or another ``kind`` of file);
    InputError (one line) for an unreadable file, invalid JSON or a non-finite number."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read {kind} {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise InputError(f"{kind} {path} is not a UTF-8 text file") from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except InputError as exc:
        raise InputError(f"{kind} {path}: {str(exc).removeprefix('scene: ')}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{kind} {path}: not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None


def load(path):
    """Read and validate a scene file; InputError (one line) on any problem."""
    return validate(read_json(path), source=str(path))


def _reject_constant(name):
    raise InputError(f"scene: {name} is not a finite number; JSON numbers must be finite")


def dumps(data):
    """A scene dict as the canonical file text (2-space indent, trailing newline)."""
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def sampling(rd) -> dict:
    """samples, adaptive_threshold and min_samples from a render block. Neither samples nor
    a threshold given: the defaults (adaptive sampling, DEFAULT_*); samples alone: that many
    fixed samples per pixel (what a sample count meant before adaptive sampling); a
    threshold: adaptive sampling, samples the most (default DEFAULT_SAMPLES); threshold 0
    alone: DEFAULT_FIXED_SAMPLES fixed."""
    if "samples" in rd and "adaptive_threshold" not in rd:
        return {"samples": rd["samples"], "adaptive_threshold": 0.0, "min_samples": int(rd.get("min_samples", 0))}
    threshold = float(rd.get("adaptive_threshold", DEFAULT_ADAPTIVE_THRESHOLD))
    if threshold == 0:
        return {"samples": int(rd.get("samples", DEFAULT_FIXED_SAMPLES)), "adaptive_threshold": 0.0,
                "min_samples": int(rd.get("min_samples", 0))}
    return {"samples": int(rd.get("samples", DEFAULT_SAMPLES)), "adaptive_threshold": threshold,
            "min_samples": int(rd.get("min_samples", DEFAULT_MIN_SAMPLES if threshold > 0 else 0))}


def seed_scene_dict(experiment="exp1", engine="CYCLES", samples=None):
    """The seed's experiment as a scene dict (the built-in default scene is 'exp1')."""
    from .core.slides import printed

    i = printed.INPUTS[experiment]
    return {
        "name": f"seed-{experiment}",
        "description": f"The seed slides' {'Experiment 1' if experiment == 'exp1' else 'Experiment 2'}: "
                       "its IOP/EOP and eight object points, as 12 m emissive discs.",
        "camera": {"xp_mm": i["xp"], "yp_mm": i["yp"], "cx_mm": i["cx"], "cy_mm": i["cy"],
                   "alpha_rad": i["alpha"], "X0": i["X0"], "Y0": i["Y0"], "Z0": i["Z0"],
                   "omega_deg": i["omega_deg"], "phi_deg": i["phi_deg"], "kappa_deg": i["kappa_deg"],
                   "width_px": 2600, "height_px": 2600, "pixel_pitch_mm": 0.1},
        "targets": {"kind": "disc", "size": 12.0, "normal": "camera",
                    "points": [{"id": k + 1, "X": X, "Y": Y, "Z": Z} for k, (X, Y, Z) in enumerate(printed.POINTS)]},
        "render": {"engine": engine, **({"samples": samples} if samples else {}), "seed": 0},
        "origin": [1000.0, 1000.0, 100.0],
    }
