"""Calibration files in and out: OpenCV FileStorage (YAML, XML, JSON) and COLMAP
``cameras.txt``, to and from the scene file's camera block (pure: no bpy; cv2 only for
FileStorage).

Conventions (docs/calibration.md, "Conventions"):

* ``Intrinsics`` is a camera in OpenCV's pixel terms: K (fx, s, u0; fy, v0), u right,
  v down, the first pixel's centre at (0, 0); the image size; OpenCV's distortion.
* COLMAP puts the centre of the top-left pixel at (0.5, 0.5): its cx = u0 + 0.5,
  cy = v0 + 0.5. Its models SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV and
  FULL_OPENCV are OpenCV's distortion with some coefficients fixed at 0; COLMAP has no skew.
* The camera block (``vocabulary``; image frame x right, y up, comparator mm for a pixel
  pitch p): cx_mm = fx p, cy_mm = fy p, alpha_rad = -s / fx,
  xp_mm = (u0 - (W - 1)/2) p, yp_mm = ((H - 1)/2 - v0) p (``core.frames``). The render is
  the same for any p; only the mm values scale. A calibration file has no pose: the block
  takes ``DEFAULT_POSE`` unless one is given.

Every problem with a file is one InputError line naming the file and what is wrong.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import write_text, write_with
from .core import Iop
from .core.distortion import NAMES as DISTORTION_NAMES
from .core.distortion import Distortion, as_distortion, check_no_fold
from .core.frames import iop_from_pixel_calibration_matrix, pixel_calibration_matrix
from .errors import InputError
from .vocabulary import EOP_KEYS, iop_from_values, iop_values

DEFAULT_PITCH_MM = 0.005    # the add-on's default pixel pitch (5 um); any pitch renders the same image
DEFAULT_POSE = {"X0": 0.0, "Y0": 0.0, "Z0": 0.0, "omega_deg": 0.0, "phi_deg": 0.0, "kappa_deg": 0.0}
COLMAP_PIXEL_OFFSET = 0.5   # COLMAP's centre of the top-left pixel; OpenCV's is 0

# Our key -> the spellings read, first the one written. The lower-case spellings are
# what cv2.FileStorage users and OpenCV 3/4's calibration samples write; the capitalised
# ones are what OpenCV 2.4's tutorial sample camera_calibration.cpp wrote
# (out_camera_data.xml/yml; tests/test_calibration.py cites the sources).
OPENCV_KEYS = {
    "camera_matrix": ("camera_matrix", "Camera_Matrix"),
    "distortion_coefficients": ("distortion_coefficients", "Distortion_Coefficients"),
    "image_width": ("image_width", "image_Width"),
    "image_height": ("image_height", "image_Height"),
}
OPENCV_SUFFIXES = (".yml", ".yaml", ".xml", ".json")
COLMAP_SUFFIXES = (".txt",)
# ROS camera_info files (plain YAML, the same keys) name their model; these are OpenCV's.
OPENCV_DISTORTION_MODELS = ("plumb_bob", "rational_polynomial")

# COLMAP's parameter lists (colmap/sensor/models.h) and which of OpenCV's coefficients each sets.
COLMAP_MODELS = {
    "SIMPLE_PINHOLE": ("f", "cx", "cy"),
    "PINHOLE": ("fx", "fy", "cx", "cy"),
    "SIMPLE_RADIAL": ("f", "cx", "cy", "k"),
    "RADIAL": ("f", "cx", "cy", "k1", "k2"),
    "OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"),
    "FULL_OPENCV": ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
}
COLMAP_HEADER = ("# Camera list with one line of data per camera:\n"
                 "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n")
SKEW_NOTE = ("OpenCV's K keeps the skew K[0][1], but cv2.projectPoints and cv2.calibrateCamera ignore it")


@dataclass(frozen=True)
class Intrinsics:
    """A camera in OpenCV's pixel terms: K (3, 3) = [[fx, s, u0], [0, fy, v0], [0, 0, 1]]
    with the first pixel's centre at (0, 0) and v down, the image size, and OpenCV's
    distortion (None: none)."""

    K: np.ndarray
    width_px: int
    height_px: int
    dist: Distortion | None = None

    @property
    def skew(self) -> float:
        return float(self.K[0, 1])


# ---------------------------------------------------------------------------- reading


def _read_text(path) -> str:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"calibration file {path}: no such file")
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"calibration file {path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise InputError(f"calibration file {path}: cannot read it ({exc.strerror})") from None


def read(path, camera_id=None) -> Intrinsics:
    """An OpenCV (.yml, .yaml, .xml, .json) or COLMAP (.txt) calibration file; other names
    by their content. ``camera_id`` picks a COLMAP camera (default: the first)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".bin":
        raise InputError(f"calibration file {path}: COLMAP's binary model is not read; convert it with "
                         "'colmap model_converter --output_type TXT' and give cameras.txt")
    if suffix in COLMAP_SUFFIXES:
        return read_colmap(path, camera_id)
    if suffix not in OPENCV_SUFFIXES:
        head = _read_text(path).lstrip()[:20]
        if not head.startswith(("%YAML", "<?xml", "<opencv_storage", "{")):
            raise InputError(f"calibration file {path}: cannot tell its format; name it .yml, .yaml, .xml or "
                             ".json (OpenCV FileStorage) or .txt (COLMAP cameras.txt)")
    if camera_id is not None:
        raise InputError(f"calibration file {path}: a camera id picks a camera of a COLMAP cameras.txt; "
                         "an OpenCV file holds one camera")
    return read_opencv(path)


def _cv_message(exc) -> str:
    """OpenCV's own reason, one line, from a cv2.error (or the SystemError wrapping one)."""
    inner = exc.__cause__ or exc.__context__ or exc
    msg = " ".join(str(inner).split())
    if "error: " in msg:
        msg = msg.split("error: ", 1)[1]
    return msg.split(" in function")[0]


def _filestorage(text, path):
    import cv2

    if not text.lstrip().startswith(("%YAML", "<", "{")):
        # plain YAML (ROS camera_info, PyYAML): FileStorage wants OpenCV's directive first
        text = "%YAML:1.0\n" + text
    try:
        fs = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except (cv2.error, SystemError) as exc:
        raise InputError(f"calibration file {path}: not a readable OpenCV FileStorage file "
                         f"({_cv_message(exc)})") from None
    if not fs.isOpened():
        raise InputError(f"calibration file {path}: not a readable OpenCV FileStorage file")
    return fs


def _node(fs, key, path):
    """(spelling, node) of one of OPENCV_KEYS[key]; InputError naming them when none is there."""
    for name in OPENCV_KEYS[key]:
        n = fs.getNode(name)
        if not n.empty() and not n.isNone():
            return name, n
    spellings = " or ".join(OPENCV_KEYS[key])
    have = ", ".join(fs.root().keys()) if fs.root().isMap() else "none"
    raise InputError(f"calibration file {path}: missing {spellings} (its keys: {have})")


def _numbers(seq, where, path) -> list:
    out = []
    for i in range(seq.size()):
        v = seq.at(i)
        if not (v.isReal() or v.isInt()):
            raise InputError(f"calibration file {path}: {where}: value {i + 1} is not a number")
        out.append(v.real())
    return out


def _matrix(node, name, path) -> np.ndarray:
    """A FileStorage matrix (opencv-matrix), a plain map rows/cols/data (ROS camera_info)
    or a sequence of numbers (a vector)."""
    import cv2

    if node.isSeq():
        m = np.array(_numbers(node, name, path), float).reshape(1, -1)
    elif node.isMap() and node.getNode("dt").empty():
        parts = {k: node.getNode(k) for k in ("rows", "cols", "data")}
        missing = [k for k, v in parts.items() if v.empty()]
        if missing or not parts["data"].isSeq():
            raise InputError(f"calibration file {path}: {name}: not a matrix (a map needs rows, cols and a "
                             f"data list{'; missing ' + ', '.join(missing) if missing else ''})")
        rows, cols = int(parts["rows"].real()), int(parts["cols"].real())
        values = _numbers(parts["data"], f"{name}.data", path)
        if rows < 1 or cols < 1 or len(values) != rows * cols:
            raise InputError(f"calibration file {path}: {name}: {len(values)} values for {rows}x{cols}")
        m = np.array(values, float).reshape(rows, cols)
    else:
        try:
            m = node.mat()
        except cv2.error as exc:
            raise InputError(f"calibration file {path}: {name}: not a matrix ({_cv_message(exc)})") from None
        if m is None:
            raise InputError(f"calibration file {path}: {name}: not a matrix")
        m = np.asarray(m, float)
        if m.ndim == 3:                      # a multi-channel matrix: its channels are columns
            m = m.reshape(m.shape[0], -1)
        m = m.reshape(m.shape[0], -1) if m.ndim else m.reshape(1, 1)
    if not np.all(np.isfinite(m)):
        raise InputError(f"calibration file {path}: {name}: values must be finite; got {m.ravel().tolist()}")
    return m


def _size(fs, key, path) -> int:
    name, n = _node(fs, key, path)
    v = n.real() if (n.isInt() or n.isReal()) else math.nan
    if not (math.isfinite(v) and v == int(v) and 1 <= v <= 16384):
        raise InputError(f"calibration file {path}: {name} must be a whole number of pixels in 1..16384; "
                         f"got {n.string() or v}")
    return int(v)


def check_K(K, path) -> np.ndarray:
    """K as OpenCV's (3, 3) upper-triangular calibration matrix, K[2][2] = 1, fx, fy > 0."""
    K = np.asarray(K, float)
    if K.shape != (3, 3):
        raise InputError(f"calibration file {path}: the camera matrix must be 3x3; got "
                         f"{'x'.join(map(str, K.shape))}")
    if not np.all(np.isfinite(K)):
        raise InputError(f"calibration file {path}: the camera matrix must be finite; got {K.tolist()}")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise InputError(f"calibration file {path}: the focal lengths must be > 0; got fx={K[0, 0]!r}, "
                         f"fy={K[1, 1]!r}")
    tol = 1e-12 * max(K[0, 0], K[1, 1])
    if abs(K[1, 0]) > tol or abs(K[2, 0]) > 1e-12 or abs(K[2, 1]) > 1e-12 or abs(K[2, 2] - 1) > 1e-12:
        raise InputError(f"calibration file {path}: the camera matrix must be [[fx, s, u0], [0, fy, v0], "
                         f"[0, 0, 1]]; got {K.tolist()}")
    K = K.copy()
    K[1, 0] = K[2, 0] = K[2, 1] = 0.0
    K[2, 2] = 1.0
    return K


def _distortion(values, path, where) -> Distortion | None:
    try:
        d = Distortion.from_opencv(values)
    except InputError as exc:
        raise InputError(f"calibration file {path}: {where}: {exc}") from None
    return None if d.is_zero else d


def read_opencv(path) -> Intrinsics:
    """An OpenCV FileStorage calibration (YAML, XML or JSON, any OpenCV version, and ROS
    camera_info YAML): camera_matrix, distortion_coefficients, image_width, image_height
    (or the OpenCV 2.4 tutorial's Camera_Matrix, Distortion_Coefficients, image_Width,
    image_Height). Extrinsics in the file are ignored."""
    fs = _filestorage(_read_text(path), path)
    try:
        fisheye = fs.getNode("fisheye_model")
        if not fisheye.empty() and (fisheye.isInt() or fisheye.isReal()) and fisheye.real() != 0:
            raise InputError(f"calibration file {path}: fisheye_model is set: OpenCV's fisheye model is not "
                             "modelled (only its pinhole distortion k1, k2, p1, p2, k3[, k4, k5, k6])")
        model = fs.getNode("distortion_model")
        if model.isString() and model.string() not in OPENCV_DISTORTION_MODELS:
            raise InputError(f"calibration file {path}: distortion_model {model.string()!r} is not modelled; "
                             f"choose from {OPENCV_DISTORTION_MODELS}")
        k_name, k_node = _node(fs, "camera_matrix", path)
        K = check_K(_matrix(k_node, k_name, path), path)
        d_name, d_node = _node(fs, "distortion_coefficients", path)
        d = _matrix(d_node, d_name, path)
        if min(d.shape) != 1:
            raise InputError(f"calibration file {path}: {d_name} must be a vector (1xN or Nx1); got "
                             f"{d.shape[0]}x{d.shape[1]}")
        dist = _distortion(d.ravel(), path, d_name)
        W, H = _size(fs, "image_width", path), _size(fs, "image_height", path)
    finally:
        fs.release()
    return Intrinsics(K, W, H, dist)


def _colmap_cameras(text, path) -> dict:
    """{camera id: (line number, model, width, height, params as text)} in file order."""
    cams = {}
    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.split()
        where = f"calibration file {path} line {lineno}"
        if len(parts) < 4:
            raise InputError(f"{where}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]; got {s!r}")
        try:
            cid, W, H = int(parts[0]), int(parts[2]), int(parts[3])
        except ValueError:
            raise InputError(f"{where}: CAMERA_ID, WIDTH and HEIGHT must be integers; got {s!r}") from None
        if cid in cams:
            raise InputError(f"{where}: camera id {cid} appears twice (line {cams[cid][0]} too)")
        cams[cid] = (lineno, parts[1], W, H, parts[4:])
    if not cams:
        raise InputError(f"calibration file {path}: no camera in it (COLMAP cameras.txt: one line "
                         "CAMERA_ID MODEL WIDTH HEIGHT PARAMS[] per camera)")
    return cams


def read_colmap(path, camera_id=None) -> Intrinsics:
    """One camera of a COLMAP cameras.txt: ``camera_id``, default the first in the file.
    COLMAP's cx, cy (top-left pixel centre at 0.5) become OpenCV's u0 = cx - 0.5,
    v0 = cy - 0.5."""
    cams = _colmap_cameras(_read_text(path), path)
    if camera_id is None:
        camera_id = next(iter(cams))
    if camera_id not in cams:
        raise InputError(f"calibration file {path}: no camera with id {camera_id}; it has id(s) "
                         f"{', '.join(map(str, cams))}")
    lineno, model, W, H, raw = cams[camera_id]
    where = f"calibration file {path} line {lineno} (camera {camera_id})"
    if model not in COLMAP_MODELS:
        raise InputError(f"{where}: COLMAP model {model} has no equivalent here; choose from "
                         f"{', '.join(COLMAP_MODELS)}")
    names = COLMAP_MODELS[model]
    if len(raw) != len(names):
        raise InputError(f"{where}: {model} has {len(names)} parameters ({', '.join(names)}); got {len(raw)}")
    try:
        v = dict(zip(names, map(float, raw)))
    except ValueError:
        raise InputError(f"{where}: parameters must be numbers; got {' '.join(raw)}") from None
    bad = [k for k, x in v.items() if not math.isfinite(x)]
    if bad:
        raise InputError(f"{where}: parameters must be finite; got {', '.join(f'{k}={v[k]}' for k in bad)}")
    if not (1 <= W <= 16384 and 1 <= H <= 16384):
        raise InputError(f"{where}: WIDTH and HEIGHT must be in 1..16384; got {W}, {H}")
    fx, fy = (v["f"], v["f"]) if "f" in v else (v["fx"], v["fy"])
    if not (fx > 0 and fy > 0):
        raise InputError(f"{where}: the focal length must be > 0; got "
                         + (f"f={fx!r}" if "f" in v else f"fx={fx!r}, fy={fy!r}"))
    if "k" in v:
        v["k1"] = v.pop("k")
    K = np.array([[fx, 0.0, v["cx"] - COLMAP_PIXEL_OFFSET], [0.0, fy, v["cy"] - COLMAP_PIXEL_OFFSET],
                  [0.0, 0.0, 1.0]])
    d = Distortion(**{k: v[k] for k in DISTORTION_NAMES if k in v})
    return Intrinsics(K, W, H, None if d.is_zero else d)


# ------------------------------------------------------------------ the camera block


def distortion_values(dist: Distortion | None) -> dict | None:
    """The scene file's "distortion" object: k1, k2, p1, p2, k3, and k4..k6 when any is
    non-zero; None without a distortion."""
    if dist is None or dist.is_zero:
        return None
    a = dist.as_array()
    n = 8 if np.any(a[5:] != 0) else 5
    return {k: float(x) for k, x in zip(DISTORTION_NAMES[:n], a[:n])}


def camera_block(intr: Intrinsics, pitch_mm: float = DEFAULT_PITCH_MM, pose: dict | None = None,
                 source="calibration") -> dict:
    """The scene file's camera block (``vocabulary``'s keys, width_px, height_px,
    pixel_pitch_mm, and "distortion" when there is one) for a pixel pitch ``pitch_mm``
    and a pose (EOP_KEYS; default ``DEFAULT_POSE``). Refuses a distortion that folds the
    image over inside the frame (the scene file would: ``scene_file``)."""
    if not (isinstance(pitch_mm, (int, float)) and math.isfinite(pitch_mm) and pitch_mm > 0):
        raise InputError(f"the pixel pitch must be a finite number > 0 (mm); got {pitch_mm!r}")
    pose = dict(DEFAULT_POSE if pose is None else pose)
    if set(pose) != set(EOP_KEYS) or not all(math.isfinite(float(pose[k])) for k in EOP_KEYS):
        raise InputError(f"the pose needs finite {', '.join(EOP_KEYS)}; got {pose}")
    W, H, p = intr.width_px, intr.height_px, float(pitch_mm)
    block = {**iop_values(iop_from_pixel_calibration_matrix(intr.K, W, H, p)),
             **{k: float(pose[k]) for k in EOP_KEYS},
             "width_px": int(W), "height_px": int(H), "pixel_pitch_mm": p}
    dist = distortion_values(intr.dist)
    if dist is not None:
        try:
            check_no_fold(intr.dist, iop_from_values(block), W * p / 2, H * p / 2)
        except InputError as exc:
            raise InputError(f"{source}: {exc}; neither the scene file nor Blender's camera can show it") from None
        block["distortion"] = dist
    return block


_CAMERA_VALIDATOR = None


def _camera_validator():
    global _CAMERA_VALIDATOR
    if _CAMERA_VALIDATOR is None:
        import jsonschema

        from .scene_file import SCHEMA

        _CAMERA_VALIDATOR = jsonschema.Draft202012Validator(SCHEMA["properties"]["camera"])
    return _CAMERA_VALIDATOR


def validate_camera_block(block, source="camera") -> dict:
    """A camera block checked against the scene file's own schema (``scene_file.SCHEMA``);
    InputError (one line) naming the field."""
    import jsonschema

    errors = list(_camera_validator().iter_errors(block))
    if errors:
        err = jsonschema.exceptions.best_match(errors)
        where = ".".join(str(p) for p in err.absolute_path)
        raise InputError(f"{source}: camera{'.' + where if where else ''}: {err.message}")
    return block


def intrinsics_from_block(block: dict, source="camera") -> Intrinsics:
    """The camera block as OpenCV pixels (``core.frames.pixel_calibration_matrix``)."""
    validate_camera_block(block, source)
    iop: Iop = iop_from_values(block)
    K = pixel_calibration_matrix(iop, block["width_px"], block["height_px"], float(block["pixel_pitch_mm"]))
    try:
        dist = as_distortion(block.get("distortion"))
    except InputError as exc:
        raise InputError(f"{source}: camera.distortion: {exc}") from None
    return Intrinsics(K, int(block["width_px"]), int(block["height_px"]),
                      None if dist is None or dist.is_zero else dist)


def intrinsics_from_iop(iop: Iop, width_px: int, height_px: int, pitch_mm: float,
                        dist: Distortion | None = None) -> Intrinsics:
    """IOP (mm) on a W x H grid of pitch ``pitch_mm`` as OpenCV pixels."""
    K = pixel_calibration_matrix(iop, width_px, height_px, pitch_mm)
    return Intrinsics(K, int(width_px), int(height_px), None if dist is None or dist.is_zero else dist)


# ---------------------------------------------------------------------------- writing


def opencv_coefficients(dist: Distortion | None) -> np.ndarray:
    """OpenCV's distortion row (1, 5), or (1, 8) when any of k4..k6 is non-zero; zeros without one."""
    return np.zeros((1, 5)) if dist is None else np.asarray(dist.opencv(), float).reshape(1, -1)


def write_opencv_file(path, K, width_px, height_px, dist: Distortion | None = None, extra=()) -> Path:
    """An OpenCV FileStorage file (YAML, XML or JSON by the suffix), atomically: image_width,
    image_height, camera_matrix (K in px, first pixel centre at (0, 0)),
    distortion_coefficients, then the (key, value) pairs ``extra``. The one writer of
    OpenCV calibrations (the dataset's per-view files too)."""
    import cv2

    def write(tmp):
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
        if not fs.isOpened():
            raise OSError(f"cv2.FileStorage cannot write {tmp}")
        fs.write("image_width", int(width_px))
        fs.write("image_height", int(height_px))
        fs.write("camera_matrix", np.array(K, float))
        fs.write("distortion_coefficients", opencv_coefficients(dist))
        for key, value in extra:
            fs.write(key, value)
        fs.release()
    return write_with(path, write)


def write_opencv(intr: Intrinsics, path) -> Path:
    """``intr`` as an OpenCV calibration file (.yml, .yaml, .xml or .json). K keeps any
    skew (``SKEW_NOTE``)."""
    if Path(path).suffix.lower() not in OPENCV_SUFFIXES:
        raise InputError(f"{path}: an OpenCV calibration file ends in {', '.join(OPENCV_SUFFIXES)}")
    return write_opencv_file(path, intr.K, intr.width_px, intr.height_px, intr.dist)


def colmap_camera(K, dist: Distortion | None = None) -> tuple[str, list]:
    """(COLMAP model, params) of an OpenCV camera: PINHOLE without distortion, OPENCV with
    k1, k2, p1, p2 only, FULL_OPENCV when k3 or k4..k6 != 0; cx, cy shifted by 0.5. A
    skewed K has no COLMAP model: InputError."""
    K = np.asarray(K, float)
    if K[0, 1] != 0:
        raise InputError(f"a skewed camera (K[0][1] = {K[0, 1]!r}, alpha_rad != 0) has no COLMAP model; "
                         f"{SKEW_NOTE}")
    pin = [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]) + COLMAP_PIXEL_OFFSET,
           float(K[1, 2]) + COLMAP_PIXEL_OFFSET]
    if dist is None or dist.is_zero:
        return "PINHOLE", pin
    a = [float(x) for x in dist.as_array()]
    if any(x != 0 for x in a[4:]):
        return "FULL_OPENCV", pin + a
    return "OPENCV", pin + a[:4]


def colmap_camera_line(camera_id, K, width_px, height_px, dist: Distortion | None = None) -> str:
    """One line of cameras.txt, ``colmap_camera``'s model, full precision (repr). The one
    writer of COLMAP cameras (the dataset's export too)."""
    model, params = colmap_camera(K, dist)
    return f"{camera_id} {model} {int(width_px)} {int(height_px)} " + " ".join(repr(x) for x in params)


def write_colmap(intr: Intrinsics, path, camera_id=1) -> Path:
    """``intr`` as a COLMAP cameras.txt with one camera, atomically."""
    line = colmap_camera_line(camera_id, intr.K, intr.width_px, intr.height_px, intr.dist)
    return write_text(path, COLMAP_HEADER + "# Number of cameras: 1\n" + line + "\n")


def write(intr: Intrinsics, path) -> Path:
    """By the suffix: .yml/.yaml/.xml/.json OpenCV, .txt COLMAP."""
    suffix = Path(path).suffix.lower()
    if suffix in COLMAP_SUFFIXES:
        return write_colmap(intr, path)
    if suffix in OPENCV_SUFFIXES:
        return write_opencv(intr, path)
    raise InputError(f"{path}: choose the format by the name: {', '.join(OPENCV_SUFFIXES)} (OpenCV) or "
                     f"{', '.join(COLMAP_SUFFIXES)} (COLMAP cameras.txt)")
