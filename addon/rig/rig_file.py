"""Rig files: several cameras, one calibration frame, test objects; validated with JSON
Schema like scene files (pure: no bpy).

A rig file holds
  cameras      a list of scene-file camera blocks, each with a unique ``id``; distortion allowed
  frame        a scene file's targets block (discs, ArUco markers or ChArUco boards): the
               calibration frame every camera films, >= 6 points, not coplanar
  test         the objects measured in 3-D, filmed apart from the frame: either
               {"size": disc diameter, "points": [{"id", "X", "Y", "Z"}, ...]} or
               {"wand": {"length": L, "size": disc diameter, "positions": [{"A": [X, Y, Z], "B": [X, Y, Z]}]}}
  render       a scene file's render block
  calibration  "dlt" (default: each camera's 11-parameter DLT from the frame, on pixels
               undistorted by its declared lens) or "resect" (the declared IOP and lens, the pose only)
  units        the ground units' name, for the reports (default "ground units")
  origin, approximate   as in a scene file, shared by every camera
Each camera becomes a ``scene_file.Scene`` holding the frame as its targets, validated as a
scene is (so every camera must see >= 6 frame points). Every problem is one InputError line
naming the field.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from .. import scene_file
from ..core.frames import project_to_pixels
from ..errors import InputError

CALIBRATIONS = ("dlt", "resect")
MIN_CAMERAS = 2
MIN_RAYS = 2                    # a test point needs two cameras to be intersected
MAX_MESSAGE = 160               # a schema message is cut to this: one line names the problem
WAND_LENGTH_RTOL = 1e-6         # a wand position's |B - A| may differ from the length by this, relative

_S = scene_file.SCHEMA["properties"]
_NUM = {"type": "number"}
_POS = {"type": "number", "exclusiveMinimum": 0}
_VEC3 = {"type": "array", "items": _NUM, "minItems": 3, "maxItems": 3}
# a rig's cameras are ideal: the sensor, aperture and motion blocks of a scene's camera are for
# `dltlab dataset` and `dltlab check`, and a rig file refuses them (an unknown key)
_CAMERA = {**_S["camera"], "required": ["id", *_S["camera"]["required"]],
           "properties": {"id": {"type": "string", "minLength": 1, "pattern": "^[A-Za-z0-9_.-]+$"},
                          **{k: v for k, v in _S["camera"]["properties"].items()
                             if k not in ("sensor", "aperture", "motion")}}}
_TEST = {
    "type": "object", "additionalProperties": False,
    "oneOf": [{"required": ["points"]}, {"required": ["wand"]}],
    "properties": {
        "size": {**_POS, "description": "the test discs' diameter, ground units (default: the frame's disc size)"},
        "points": {"type": "array", "minItems": 1,
                   "items": {"type": "object", "additionalProperties": False, "required": ["id", "X", "Y", "Z"],
                             "properties": {"id": {"type": "integer", "minimum": 0}, "X": _NUM, "Y": _NUM,
                                            "Z": _NUM}}},
        "wand": {"type": "object", "additionalProperties": False, "required": ["length", "size", "positions"],
                 "properties": {"length": _POS, "size": _POS,
                                "positions": {"type": "array", "minItems": 1,
                                              "items": {"type": "object", "additionalProperties": False,
                                                        "required": ["A", "B"], "properties": {"A": _VEC3,
                                                                                               "B": _VEC3}}}}},
    },
}
SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "dltlab rig",
    "type": "object", "additionalProperties": False,
    "required": ["name", "cameras", "frame", "test", "render"],
    "properties": {
        "name": {"type": "string", "minLength": 1},
        "description": {"type": "string"},
        "units": {"type": "string", "minLength": 1, "maxLength": 20},
        "cameras": {"type": "array", "minItems": 1, "items": _CAMERA},
        "frame": _S["targets"],
        "test": _TEST,
        "render": _S["render"],
        "calibration": {"enum": list(CALIBRATIONS)},
        "origin": _S["origin"],
        "approximate": _S["approximate"],
    },
}


@dataclass
class TestObjects:
    """What the rig measures: discs at ``points`` (N, 3), facing each camera that films
    them (as a ball looks the same from every side). ``wand``: the (A, B) row pairs of a
    wand's positions, None for test points."""

    ids: list                        # point ids: the file's integers, or "wand<k>_A" / "wand<k>_B"
    points: np.ndarray               # (N, 3) ground
    size: float                      # disc diameter, ground units
    wand: list | None = None         # [(row of A, row of B)] per position
    wand_length: float | None = None


@dataclass
class RigCamera:
    id: str
    scene: scene_file.Scene          # the camera, with the frame as its targets


@dataclass
class Rig:
    name: str
    cameras: list                    # [RigCamera], in the file's order
    test: TestObjects
    calibration: str
    units: str
    frame_kind: str
    raw: dict = field(repr=False, default_factory=dict)

    @property
    def camera_ids(self) -> list:
        return [c.id for c in self.cameras]

    def test_scene(self, k, rows=None) -> scene_file.Scene:
        """Camera ``k``'s scene holding the test discs of ``rows`` (default all) in place of
        the frame; their Blender ids are the rows (``TestObjects.ids`` name them)."""
        rows = np.arange(len(self.test.ids)) if rows is None else np.asarray(rows, int)
        sc = self.cameras[k].scene
        return replace(sc, target_kind="disc", ids=[int(r) for r in rows], points=self.test.points[rows],
                       point_normals=[None] * len(rows), target_normal="camera", target_size=self.test.size,
                       boards=[], planar=False)


def _message(err) -> str:
    """jsonschema's message, without the long dumps of the offending value it quotes for
    a list that is too short and a block that is neither one thing nor the other."""
    if err.validator == "minItems":
        return f"{len(err.instance)} given; at least {err.validator_value} needed"
    if err.validator == "oneOf" and isinstance(err.instance, dict):
        keys = [k for alt in err.validator_value for k in alt.get("required", [])]
        given = [k for k in keys if k in err.instance]
        return (f"give one of {', '.join(keys)}; got " + (" and ".join(given) if given else "neither"))
    msg = err.message
    return msg if len(msg) <= MAX_MESSAGE else msg[:MAX_MESSAGE - 3] + "..."


def validate(data, source="rig") -> Rig:
    """Validate a parsed rig dict; returns a Rig or raises InputError (one line)."""
    import jsonschema

    errors = sorted(scene_file.validator(SCHEMA).iter_errors(data), key=lambda e: (list(e.absolute_path), e.message))
    if errors:
        err = jsonschema.exceptions.best_match(errors)
        path = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err.absolute_path).lstrip(".")
        raise InputError(f"{source}: {path or 'rig'}: {_message(err)}")
    cams = data["cameras"]
    if len(cams) < MIN_CAMERAS:
        raise InputError(f"{source}: cameras: a rig needs at least {MIN_CAMERAS} cameras to measure in 3-D; "
                         f"got {len(cams)}")
    ids = [c["id"] for c in cams]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise InputError(f"{source}: cameras: duplicate camera id(s) {dup}")
    frame = data["frame"]
    _, frame_pts, _, _, planar = scene_file.target_points(frame, source, where="frame")
    if planar:
        raise InputError(f"{source}: frame: the frame's points lie on one plane (a single board); the "
                         "11-parameter DLT needs a 3-D frame: use two or more boards at different angles")
    origin = data.get("origin", frame_pts.mean(0).round(0).tolist())
    cameras = []
    for k, cam in enumerate(cams):
        scene = {"name": f"{data['name']}: {cam['id']}", "camera": {x: v for x, v in cam.items() if x != "id"},
                 "targets": frame, "render": data["render"], "origin": origin}
        if "approximate" in data:
            scene["approximate"] = data["approximate"]
        sc = scene_file.validate(scene, f"{source}: cameras[{k}] ({cam['id']})")
        if sc.dist is not None and sc.dist.rational:
            raise InputError(f"{source}: cameras[{k}] ({cam['id']}): distortion: k4, k5, k6 (a rational lens) have "
                             "no place in Argus's camera profile or aniposelib's five coefficients; a rig takes "
                             "k1, k2, p1, p2, k3")
        cameras.append(RigCamera(cam["id"], sc))
    test = _test_objects(data["test"], frame, source)
    rig = Rig(data["name"], cameras, test, data.get("calibration", "dlt"), data.get("units", "ground units"),
              frame["kind"], raw=data)
    _check_test_visibility(rig, source)
    return rig


def _test_objects(test, frame, source) -> TestObjects:
    if "wand" in test:
        if "size" in test:
            raise InputError(f"{source}: test.size: a wand has its own size (test.wand.size); test.size is "
                             "for test points")
        w = test["wand"]
        A = np.array([p["A"] for p in w["positions"]], float)
        B = np.array([p["B"] for p in w["positions"]], float)
        lengths = np.linalg.norm(B - A, axis=1)
        bad = np.flatnonzero(np.abs(lengths - w["length"]) > WAND_LENGTH_RTOL * w["length"])
        if len(bad):
            k = int(bad[0])
            raise InputError(f"{source}: test.wand.positions[{k}]: |B - A| = {lengths[k]:.9g}, not the wand's "
                             f"length {w['length']:.9g}")
        n = len(A)
        ids = [f"wand{k + 1}_{e}" for k in range(n) for e in "AB"]
        pts = np.empty((2 * n, 3))
        pts[0::2], pts[1::2] = A, B
        return TestObjects(ids, pts, float(w["size"]), [(2 * k, 2 * k + 1) for k in range(n)], float(w["length"]))
    ids = [p["id"] for p in test["points"]]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise InputError(f"{source}: test.points: duplicate id(s) {dup}")
    if "size" in test:
        size = float(test["size"])
    elif frame["kind"] == "disc":
        size = float(frame["size"])
    else:
        raise InputError(f"{source}: test.size: the test discs' diameter is needed (the frame has no discs "
                         "whose size it could take)")
    return TestObjects(ids, np.array([[p["X"], p["Y"], p["Z"]] for p in test["points"]], float), size)


def visibility(rig) -> np.ndarray:
    """(cameras, test points) bool: which declared camera sees which test point in its frame."""
    out = np.zeros((len(rig.cameras), len(rig.test.ids)), bool)
    for k, c in enumerate(rig.cameras):
        sc = c.scene
        out[k] = project_to_pixels(rig.test.points, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm,
                                   sc.dist).visible
    return out


def _check_test_visibility(rig, source):
    seen = visibility(rig).sum(0)
    short = np.flatnonzero(seen < MIN_RAYS)
    if len(short):
        k = int(short[0])
        more = f" (and {len(short) - 1} more)" if len(short) > 1 else ""
        raise InputError(f"{source}: test: test point {rig.test.ids[k]!r}{more} is seen by {int(seen[k])} "
                         f"camera(s); intersection needs at least {MIN_RAYS}")


def load(path) -> Rig:
    """Read and validate a rig file; InputError (one line) on any problem."""
    return validate(scene_file.read_json(path, "rig"), source=str(path))
