"""The readers of a user's own files for ``dltlab score``: detections (CSV), poses
(COLMAP images.txt or CSV), DLT coefficients (DLTdv, Argus, easyWand) and calibrations
(OpenCV FileStorage, COLMAP cameras.txt, aniposelib / FreeMoCap calibration.toml).

Each reader returns numpy arrays, validated; every problem is one InputError line naming
the file, the line where one applies ("FILE line N: ..."), and the bad value. Values are
returned as the file has them: pixel coordinates are converted only by
``to_opencv_pixels``, on request, because only the user knows their convention.

Pixel conventions (``PIXEL_ORIGINS``: the coordinate of the first pixel's centre):

* ``centre`` (0.0), OpenCV's and ours: u right, v down, the first pixel's centre at (0, 0).
* ``corner`` (0.5), COLMAP's and any pixel-corner origin: the image's top-left corner at
  (0, 0), so the first pixel's centre at (0.5, 0.5).
* ``matlab`` (1.0), MATLAB's image axes (imshow, DLTdv's digitised points): the first
  pixel's centre at (1, 1).

and ``v_origin``: ``upper``, v measured down from the top row; ``lower``, v measured up
from the bottom row (the bottom row's centre at v = origin), which needs the image height.

Poses are world to camera in OpenCV's camera axes [right, down, forward]:
x_cam = R X + t, R from a Hamilton quaternion (qw, qx, qy, qz), w first, as COLMAP writes.
"""

import csv
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import calibration
from ..calibration import Intrinsics, check_K
from ..errors import InputError

PIXEL_ORIGINS = {"centre": 0.0, "corner": 0.5, "matlab": 1.0}
V_ORIGINS = ("upper", "lower")
# A quaternion off unit norm by more than this is a typo, not rounding: even 4
# significant digits per component keep the norm within ~1e-4 of 1.
QUATERNION_NORM_TOL = 1e-3
DETECTION_COLUMNS = ("image", "id", "u", "v")
POSE_COLUMNS = ("image", "qw", "qx", "qy", "qz", "tx", "ty", "tz")
COLMAP_IMAGE_FIELDS = "IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"
DLT_ROWS = 11
# cv2.calibrateCameraExtended's stdDeviationsIntrinsics order; the thin-prism and tilt
# terms after k6 (s1..s4, taux, tauy) are not modelled (core.distortion), so not kept.
SIGMA_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
SIGMA_NODE = "stdDeviationsIntrinsics"
MAX_SIZE_PX = 16384         # calibration.py's bound on an image side
QUOTE_CHARS = 80            # a quoted line is cut to this, so a message stays one short line

_INTEGER = re.compile(r"[+-]?\d+")


@dataclass(frozen=True, eq=False)
class Detections:
    """One row per detection, in file order; u, v as in the file (``to_opencv_pixels``
    converts them); ``line``: each row's 1-based line number in the file."""

    image: list[str]
    id: np.ndarray
    u: np.ndarray
    v: np.ndarray
    line: np.ndarray

    def __len__(self):
        return len(self.image)


@dataclass(frozen=True, eq=False)
class Poses:
    """One pose per image, in file order: x_cam = R_world_to_camera[i] @ X + t[i] (OpenCV's
    camera axes [right, down, forward]); ``line``: the 1-based line of each pose."""

    image: list[str]
    R_world_to_camera: np.ndarray
    t: np.ndarray
    line: np.ndarray

    def __len__(self):
        return len(self.image)


@dataclass(frozen=True, eq=False)
class Dlt:
    """The 11 DLT coefficients L1..L11 of each camera (one row per column of the file)."""

    L: np.ndarray
    columns: int


# ---------------------------------------------------------------------------- pixels


def to_opencv_pixels(u, v, pixel_origin="centre", v_origin="upper", height_px=None):
    """(u, v) in OpenCV's pixels (first pixel's centre at (0, 0), v down) from a file's
    convention (the module docstring): u - o, and v - o (``upper``) or (H - 1) - (v - o)
    (``lower``), o = PIXEL_ORIGINS[pixel_origin]. ``height_px`` is needed for ``lower``
    only."""
    if pixel_origin not in PIXEL_ORIGINS:
        raise InputError(f"pixel origin {pixel_origin!r}: choose from {', '.join(PIXEL_ORIGINS)}")
    if v_origin not in V_ORIGINS:
        raise InputError(f"v origin {v_origin!r}: choose from {', '.join(V_ORIGINS)}")
    o = PIXEL_ORIGINS[pixel_origin]
    u_px = np.asarray(u, float) - o
    v_px = np.asarray(v, float) - o
    if v_origin == "lower":
        if (isinstance(height_px, bool) or not isinstance(height_px, (int, np.integer))
                or not 1 <= height_px <= MAX_SIZE_PX):
            raise InputError(f"v measured up from the bottom row needs the image height, a whole number of pixels "
                             f"in 1..{MAX_SIZE_PX}; got {height_px!r}")
        v_px = (int(height_px) - 1) - v_px
    return u_px, v_px


# ---------------------------------------------------------------------------- helpers


def _read_text(path, kind) -> str:
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{kind} file {path}: a folder, not a file")
    if not p.is_file():
        raise InputError(f"{kind} file {path}: no such file")
    try:
        # utf-8-sig: spreadsheets write a byte-order mark that would otherwise stick to the first header name
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"{kind} file {path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise InputError(f"{kind} file {path}: cannot read it ({exc.strerror})") from None
    if not text.strip():
        raise InputError(f"{kind} file {path}: empty")
    return text


def _quote(s) -> str:
    s = s.strip()
    return repr(s if len(s) <= QUOTE_CHARS else s[:QUOTE_CHARS] + "...")


def _number(text, name, where) -> float:
    """A finite float; float() alone would also take '1_000' and 'nan'."""
    s = text.strip()
    try:
        if "_" in s:
            raise ValueError
        x = float(s)
    except ValueError:
        raise InputError(f"{where}: {name} {s!r} is not a number") from None
    if not math.isfinite(x):
        raise InputError(f"{where}: {name} is {s!r}, not a finite number")
    return x


def _is_number(text) -> bool:
    try:
        return "_" not in text and math.isfinite(float(text))
    except ValueError:
        return False


def _integer(text, name, where) -> int:
    s = text.strip()
    if not _INTEGER.fullmatch(s) or abs(int(s)) >= 2 ** 63:
        raise InputError(f"{where}: {name} {s!r} is not an integer")
    return int(s)


def _content_lines(text):
    """(line number, line) of every line that is neither blank nor a '#' comment."""
    return [(n, s) for n, s in enumerate(text.splitlines(), 1) if s.strip() and not s.lstrip().startswith("#")]


def _csv_fields(line, where) -> list:
    try:
        return next(csv.reader([line]))
    except csv.Error as exc:
        raise InputError(f"{where}: not a CSV line ({exc})") from None


def _csv_table(text, path, kind, columns):
    """[(line number, the fields of ``columns``, stripped)] of a CSV whose header holds
    ``columns`` (any order, any case, others ignored); blank and '#' lines skipped."""
    lines = _content_lines(text)
    if not lines:
        raise InputError(f"{kind} file {path}: no header (only blank or '#' lines); expected {','.join(columns)}")
    hn, hline = lines[0]
    where = f"{kind} file {path} line {hn}"
    header = [h.strip().lower() for h in _csv_fields(hline, where)]
    missing = [c for c in columns if c not in header]
    if missing:
        raise InputError(f"{where}: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}; the header "
                         f"is {_quote(hline)} (it needs {','.join(columns)} in any order)")
    twice = [c for c in columns if header.count(c) > 1]
    if twice:
        raise InputError(f"{where}: column {twice[0]} appears twice in the header {_quote(hline)}")
    index = [header.index(c) for c in columns]
    rows = []
    for n, line in lines[1:]:
        fields = _csv_fields(line, f"{kind} file {path} line {n}")
        if len(fields) != len(header):
            raise InputError(f"{kind} file {path} line {n}: {len(fields)} fields; the header has {len(header)} "
                             f"({_quote(line)})")
        rows.append((n, [fields[i].strip() for i in index]))
    return rows


def _frozen(a) -> np.ndarray:
    a = np.asarray(a)
    a.flags.writeable = False   # the dataclasses are frozen; so are their arrays
    return a


# ---------------------------------------------------------------------------- detections


def read_detections(path) -> Detections:
    """A detections CSV: a header holding image, id, u, v (any order, any case, extra
    columns ignored), then one row per detection; blank lines and '#' lines skipped."""
    rows = _csv_table(_read_text(path, "detections"), path, "detections", DETECTION_COLUMNS)
    if not rows:
        raise InputError(f"detections file {path}: no detections (a header and no rows)")
    image, ids, u, v, line = [], [], [], [], []
    for n, (name, i, us, vs) in rows:
        where = f"detections file {path} line {n}"
        if not name:
            raise InputError(f"{where}: the image name is empty")
        image.append(name)
        ids.append(_integer(i, "id", where))
        u.append(_number(us, "u", where))
        v.append(_number(vs, "v", where))
        line.append(n)
    return Detections(image, _frozen(np.array(ids, np.int64)), _frozen(np.array(u, float)),
                      _frozen(np.array(v, float)), _frozen(np.array(line, int)))


# ---------------------------------------------------------------------------- poses


def matrix_from_quaternion(q) -> np.ndarray:
    """Rotation matrix (..., 3, 3) of unit Hamilton quaternions (..., 4), w first
    (COLMAP's, ``dataset.exports.quaternion_from_matrix``'s inverse)."""
    q = np.asarray(q, float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _unit_quaternion(q, where) -> np.ndarray:
    q = np.asarray(q, float)
    norm = float(np.linalg.norm(q))
    if norm == 0:
        raise InputError(f"{where}: the quaternion (qw, qx, qy, qz) is zero")
    if abs(norm - 1) > QUATERNION_NORM_TOL:
        raise InputError(f"{where}: the quaternion (qw, qx, qy, qz) = ({', '.join(f'{x!r}' for x in q.tolist())}) "
                         f"has norm {norm:.6g}, not 1 (within {QUATERNION_NORM_TOL:g}): a typo?")
    return q / norm


def _colmap_images(text, path):
    """[(line number, name, q, t)] of a COLMAP images.txt. As COLMAP's own reader
    (ReadImagesText): blank and '#' lines are skipped before an image line only; the line
    right after an image line is its POINTS2D, whatever it holds (empty when the image has
    no points); the last image may lack it."""
    lines = text.splitlines()
    out, ids = [], {}
    i = 0
    while i < len(lines):
        n, s = i + 1, lines[i].strip()
        i += 1
        if not s or s.startswith("#"):
            continue
        where = f"poses file {path} line {n}"
        parts = s.split()
        if len(parts) != 10:
            raise InputError(f"{where}: a COLMAP image line is {COLMAP_IMAGE_FIELDS} (10 fields, a NAME without "
                             f"spaces); got {len(parts)} fields: {_quote(s)}")
        image_id = _integer(parts[0], "IMAGE_ID", where)
        if image_id in ids:
            raise InputError(f"{where}: IMAGE_ID {image_id} appears twice (line {ids[image_id]} too)")
        ids[image_id] = n
        _integer(parts[8], "CAMERA_ID", where)
        q = [_number(x, k, where) for x, k in zip(parts[1:5], ("QW", "QX", "QY", "QZ"))]
        t = [_number(x, k, where) for x, k in zip(parts[5:8], ("TX", "TY", "TZ"))]
        out.append((n, parts[9], _unit_quaternion(q, where), t))
        if i < len(lines):
            # an image line read here as POINTS2D is never triples (10 fields): this
            # catches a file written without the POINTS2D lines, which COLMAP would
            # silently read as half its images
            pts = lines[i].split()
            if len(pts) % 3 or not all(_is_number(x) for x in pts):
                raise InputError(f"poses file {path} line {i + 1}: not a POINTS2D line (X Y POINT3D_ID triples) "
                                 f"after the image on line {n}: {_quote(lines[i])}; COLMAP's images.txt follows "
                                 "every image line with one POINTS2D line, empty when the image has none")
            i += 1
    return out


def _csv_poses(text, path):
    out = []
    for n, (name, *vals) in _csv_table(text, path, "poses", POSE_COLUMNS):
        where = f"poses file {path} line {n}"
        if not name:
            raise InputError(f"{where}: the image name is empty")
        x = [_number(s, k, where) for s, k in zip(vals, POSE_COLUMNS[1:])]
        out.append((n, name, _unit_quaternion(x[:4], where), x[4:]))
    return out


def read_poses(path) -> Poses:
    """World-to-camera poses, one per image: a COLMAP images.txt, or a CSV with the
    header image,qw,qx,qy,qz,tx,ty,tz (any order, any case) told apart by the content (a
    first line naming qw is the CSV's header). Quaternions are normalised; one whose norm
    is off 1 by more than QUATERNION_NORM_TOL is refused."""
    text = _read_text(path, "poses")
    lines = _content_lines(text)
    first = [f.strip().lower() for f in lines[0][1].split(",")] if lines else []
    rows = _csv_poses(text, path) if "qw" in first else _colmap_images(text, path)
    if not rows:
        raise InputError(f"poses file {path}: no poses in it")
    seen = {}
    for n, name, _, _ in rows:
        if name in seen:
            raise InputError(f"poses file {path} line {n}: image {name!r} appears twice (line {seen[name]} too)")
        seen[name] = n
    q = np.array([r[2] for r in rows])
    return Poses([r[1] for r in rows], _frozen(matrix_from_quaternion(q)),
                 _frozen(np.array([r[3] for r in rows], float)), _frozen(np.array([r[0] for r in rows], int)))


# ---------------------------------------------------------------------------- DLT


def read_dlt(path) -> Dlt:
    """A DLT coefficient file as DLTdv, Argus and easyWand write it: 11 rows (L1..L11), one
    column per camera, comma or whitespace separated, no header; blank lines skipped."""
    text = _read_text(path, "DLT")
    rows = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        cells = [c.strip() for c in line.split(",")] if "," in line else line.split()
        if not rows and not all(_is_number(c) for c in cells):
            raise InputError(f"DLT file {path} line {n}: {_quote(line)} is not a row of numbers; a DLT coefficient "
                             f"file (DLTdv, Argus, easyWand) holds {DLT_ROWS} rows of numbers, one column per camera, "
                             "and no header")
        if rows and len(cells) != len(rows[0][1]):
            raise InputError(f"DLT file {path} line {n}: {len(cells)} values; line {rows[0][0]} has "
                             f"{len(rows[0][1])} (one per camera)")
        rows.append((n, [_number(c, f"column {j}", f"DLT file {path} line {n}") for j, c in enumerate(cells, 1)]))
    if len(rows) != DLT_ROWS:
        ncol = len(rows[0][1])
        hint = (f"; the {len(rows) // DLT_ROWS} cameras' coefficients stacked in one column? Give each camera its "
                "own column" if ncol == 1 and len(rows) % DLT_ROWS == 0 else "")
        raise InputError(f"DLT file {path}: {len(rows)} rows of numbers; a DLT coefficient file holds {DLT_ROWS} "
                         f"(L1..L11), one column per camera{hint}")
    L = np.array([r[1] for r in rows], float).T
    return Dlt(_frozen(L), int(L.shape[0]))


# ---------------------------------------------------------------------------- calibrations


def read_calibration(path, camera=None):
    """(Intrinsics, sigmas, label) of a calibration file: ``.toml`` an aniposelib /
    FreeMoCap calibration.toml (``camera``: a section's name or key, default the first);
    anything else ``calibration.read`` (COLMAP cameras.txt: ``camera`` its integer id,
    default the first; OpenCV FileStorage: one camera, with the optional
    stdDeviationsIntrinsics as ``sigmas``, else None). ``sigmas``: {SIGMA_NAMES[i]: the
    standard deviation} for those present. ``label``: the file's name and the camera."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".toml":
        return _read_toml(path, camera)
    if suffix in calibration.COLMAP_SUFFIXES:
        camera_id = _colmap_camera_id(camera, path)
        intr = calibration.read(path, camera_id)
        ids = list(calibration._colmap_cameras(calibration._read_text(path), path))
        label = f"{p.name} camera {ids[0] if camera_id is None else camera_id}"
        if camera_id is None and len(ids) > 1:
            label += f" (the first of {len(ids)} cameras; pick one by its id)"
        return intr, None, label
    intr = calibration.read(path, camera)      # refuses a camera for an OpenCV file, and a .bin
    return intr, _opencv_sigmas(path), p.name


def _colmap_camera_id(camera, path):
    if camera is None:
        return None
    if isinstance(camera, (int, np.integer)) and not isinstance(camera, bool):
        return int(camera)
    if isinstance(camera, str) and _INTEGER.fullmatch(camera.strip()):
        return int(camera)
    raise InputError(f"calibration file {path}: camera {camera!r}: a COLMAP cameras.txt picks its camera by "
                     "CAMERA_ID, an integer")


def _opencv_sigmas(path):
    """stdDeviationsIntrinsics of an OpenCV FileStorage file (SIGMA_NAMES' order, the first
    12 kept), or None when it has none."""
    fs = calibration._filestorage(calibration._read_text(path), path)
    try:
        node = fs.getNode(SIGMA_NODE)
        if node.empty() or node.isNone():
            return None
        s = calibration._matrix(node, SIGMA_NODE, path)     # refuses non-finite values
    finally:
        fs.release()
    if min(s.shape) != 1:
        raise InputError(f"calibration file {path}: {SIGMA_NODE} must be a vector (1xN or Nx1); got "
                         f"{s.shape[0]}x{s.shape[1]}")
    s = s.ravel()
    if len(s) < 4:
        raise InputError(f"calibration file {path}: {SIGMA_NODE} needs at least fx, fy, cx, cy (4 values); "
                         f"got {len(s)}")
    if np.any(s < 0):
        raise InputError(f"calibration file {path}: {SIGMA_NODE} are standard deviations, >= 0; got {s.tolist()}")
    return {k: float(x) for k, x in zip(SIGMA_NAMES, s)}


def _nested_numbers(value, shape) -> bool:
    """``value`` is nested lists of TOML numbers (not booleans) of exactly ``shape``."""
    if not shape:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return (isinstance(value, list) and len(value) == shape[0]
            and all(_nested_numbers(x, shape[1:]) for x in value))


def _toml_array(sec, key, shape, where) -> np.ndarray:
    value = sec[key]
    if shape is None:                           # a list of any length
        shape = (len(value),) if isinstance(value, list) else (0,)
        ok = isinstance(value, list) and _nested_numbers(value, shape)
    else:
        ok = _nested_numbers(value, shape)
    if not ok:
        what = "a list of numbers" if len(shape) == 1 else f"{'x'.join(map(str, shape))} nested lists of numbers"
        raise InputError(f"{where}: {key} must be {what}; got {value!r}")
    a = np.array(value, float)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{where}: {key} must be finite; got {value!r}")
    return a


def _toml_size(sec, where):
    size = sec["size"]
    ok = isinstance(size, list) and len(size) == 2 and _nested_numbers(size, (2,))
    if ok:
        ok = all(math.isfinite(x) and x == int(x) and 1 <= x <= MAX_SIZE_PX for x in size)
    if not ok:
        raise InputError(f"{where}: size must be [width, height], two whole numbers of pixels in 1..{MAX_SIZE_PX}; "
                         f"got {size!r}")
    return int(size[0]), int(size[1])


def _read_toml(path, camera):
    """One camera of an aniposelib / FreeMoCap calibration.toml: every top-level table
    but [metadata] is a camera (as aniposelib's CameraGroup.load reads it) with name,
    size = [width, height], matrix (OpenCV's K, first pixel centre at (0, 0)),
    distortions (OpenCV's 4, 5 or 8), rotation and translation (not read here)."""
    name = Path(path).name
    text = calibration._read_text(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"calibration file {path}: not a readable TOML file ({' '.join(str(exc).split())})") from None
    cams = {k: v for k, v in doc.items() if k != "metadata"}
    for k, v in cams.items():
        if not isinstance(v, dict):
            raise InputError(f"calibration file {path}: top-level key {k!r} is not a camera section; an aniposelib "
                             "calibration.toml holds [cam_0], [cam_1], ... and [metadata]")
    if not cams:
        raise InputError(f"calibration file {path}: no camera section in it (an aniposelib calibration.toml holds "
                         "[cam_0], [cam_1], ...)")
    if camera is None:
        key = next(iter(cams))
    elif str(camera) in cams:
        key = str(camera)
    else:
        hits = [k for k, v in cams.items() if v.get("name") == str(camera)]
        if not hits:
            have = ", ".join(f"{k} ({v.get('name')!r})" for k, v in cams.items())
            raise InputError(f"calibration file {path}: no camera named {str(camera)!r} nor a section of that key; "
                             f"it has {have}")
        if len(hits) > 1:
            raise InputError(f"calibration file {path}: sections {', '.join(hits)} are all named {str(camera)!r}; "
                             "pick one by its section key")
        key = hits[0]
    sec = cams[key]
    where = f"calibration file {path} [{key}]"
    missing = [k for k in ("name", "size", "matrix", "distortions") if k not in sec]
    if missing:
        raise InputError(f"{where}: missing {', '.join(missing)} (its keys: {', '.join(sec) or 'none'})")
    if not isinstance(sec["name"], str):
        raise InputError(f"{where}: name must be a string; got {sec['name']!r}")
    fisheye = sec.get("fisheye", False)
    if not isinstance(fisheye, bool):
        raise InputError(f"{where}: fisheye must be true or false; got {fisheye!r}")
    if fisheye:
        raise InputError(f"{where}: fisheye = true: OpenCV's fisheye model is not modelled (only its pinhole "
                         "distortion k1, k2, p1, p2, k3[, k4, k5, k6])")
    W, H = _toml_size(sec, where)
    K = check_K(_toml_array(sec, "matrix", (3, 3), where), f"{path} [{key}]")
    dist = calibration._distortion(_toml_array(sec, "distortions", None, where), f"{path} [{key}]", "distortions")
    label = f"{name} [{key}] {sec['name']!r}"
    if camera is None and len(cams) > 1:
        label += f" (the first of {len(cams)} cameras; pick one by its name or section key)"
    return Intrinsics(K, W, H, dist), None, label
