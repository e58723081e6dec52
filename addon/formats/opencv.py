"""OpenCV FileStorage calibrations in and out: YAML, XML and JSON as any OpenCV version
writes them, ROS camera_info YAML, the stdDeviationsIntrinsics of
cv2.calibrateCameraExtended, and the dataset's per-view files (pure: no bpy; cv2 for
FileStorage, imported when used).

Read: camera_matrix (K in px, first pixel centre at (0, 0), v down),
distortion_coefficients (OpenCV's order), image_width, image_height, or the spellings of
OpenCV 2.4's tutorial sample (``OPENCV_KEYS``); ROS camera_info's rows/cols/data maps and
its distortion_model. Extrinsics in the file are ignored.

Written (``write_opencv_file``, the one writer of OpenCV calibrations): image_width,
image_height, camera_matrix, distortion_coefficients (5 values, or 8 when any of k4..k6
is non-zero; zeros without distortion), then any extra keys. The dataset's
``opencv/<view>.yml`` (``write_opencv_yaml``) adds R and t (x_cam = R X + t, OpenCV's
camera frame [right, down, forward]) and pixel_centre_convention.

Every problem with a file is one InputError line naming the file and what is wrong.
"""

import math
from pathlib import Path

import numpy as np

from ..atomic import write_with
from ..core.distortion import Distortion, as_distortion
from ..errors import InputError
from ._text import read_calibration_text
from .intrinsics import Intrinsics, check_K, distortion_from_file, opencv_coefficients
from .pixels import MAX_SIZE_PX

# Our key -> the spellings read, first the one written. The lower-case spellings are
# what cv2.FileStorage users and OpenCV 3/4's calibration samples write; the capitalised
# ones are what OpenCV 2.4's tutorial sample camera_calibration.cpp wrote
# (out_camera_data.xml/yml; tests/formats/test_calibration.py cites the sources).
OPENCV_KEYS = {
    "camera_matrix": ("camera_matrix", "Camera_Matrix"),
    "distortion_coefficients": ("distortion_coefficients", "Distortion_Coefficients"),
    "image_width": ("image_width", "image_Width"),
    "image_height": ("image_height", "image_Height"),
}
OPENCV_SUFFIXES = (".yml", ".yaml", ".xml", ".json")
# ROS camera_info files (plain YAML, the same keys) name their model; these are OpenCV's.
OPENCV_DISTORTION_MODELS = ("plumb_bob", "rational_polynomial")
# cv2.calibrateCameraExtended's stdDeviationsIntrinsics order; the thin-prism and tilt
# terms after k6 (s1..s4, taux, tauy) are not modelled (core.distortion), so not kept.
SIGMA_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
SIGMA_NODE = "stdDeviationsIntrinsics"


# ---------------------------------------------------------------------------- reading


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
    if not (math.isfinite(v) and v == int(v) and 1 <= v <= MAX_SIZE_PX):
        raise InputError(f"calibration file {path}: {name} must be a whole number of pixels in 1..{MAX_SIZE_PX}; "
                         f"got {n.string() or v}")
    return int(v)


def read_opencv(path) -> Intrinsics:
    """An OpenCV FileStorage calibration (YAML, XML or JSON, any OpenCV version, and ROS
    camera_info YAML): camera_matrix, distortion_coefficients, image_width, image_height
    (or the OpenCV 2.4 tutorial's Camera_Matrix, Distortion_Coefficients, image_Width,
    image_Height). Extrinsics in the file are ignored."""
    fs = _filestorage(read_calibration_text(path), path)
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
        dist = distortion_from_file(d.ravel(), path, d_name)
        W, H = _size(fs, "image_width", path), _size(fs, "image_height", path)
    finally:
        fs.release()
    return Intrinsics(K, W, H, dist)


def read_opencv_sigmas(path):
    """stdDeviationsIntrinsics of an OpenCV FileStorage file as {SIGMA_NAMES[i]: the
    standard deviation} for those present (the first 12 kept), or None when it has none."""
    fs = _filestorage(read_calibration_text(path), path)
    try:
        node = fs.getNode(SIGMA_NODE)
        if node.empty() or node.isNone():
            return None
        s = _matrix(node, SIGMA_NODE, path)     # refuses non-finite values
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


# ---------------------------------------------------------------------------- writing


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
    skew (``intrinsics.SKEW_NOTE``)."""
    if Path(path).suffix.lower() not in OPENCV_SUFFIXES:
        raise InputError(f"{path}: an OpenCV calibration file ends in {', '.join(OPENCV_SUFFIXES)}")
    return write_opencv_file(path, intr.K, intr.width_px, intr.height_px, intr.dist)


def write_opencv_yaml(view, path):
    """A dataset view's ``opencv/<view>.yml``: camera_matrix, distortion_coefficients (the
    view's k1 k2 p1 p2 k3[ k4 k5 k6], zeros without distortion), image_width,
    image_height, R and t (x_cam = R X + t, OpenCV's frame) of a ground-truth dict
    (``dataset.truth.view_truth``), and "image", the view's image file, where it is not
    the view's NNNNNN.png (a JPEG: --jpeg-quality), so a PNG dataset's files are what they
    were before JPEG views existed."""
    oc = view["opencv"]
    named = () if view["image"] == f"{view['view']:06d}.png" else (("image", view["image"]),)
    write_opencv_file(path, oc["K"], oc["width"], oc["height"], as_distortion(oc.get("dist")),
                      extra=(("R", np.array(oc["R"], float)), ("t", np.array(oc["t"], float).reshape(3, 1)),
                             ("pixel_centre_convention", "first pixel centre at (0, 0)"), *named))
