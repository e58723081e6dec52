"""Named conversions between the photogrammetric, pixel and OpenCV conventions.

Image frame (photogrammetric, also Blender's camera frame):
    [+x, +y, +z] == [right, up, backward]
OpenCV camera frame:
    [+x, +y, +z] == [right, down, forward]
Pixel grid (OpenCV): u right, v down, the first pixel's centre at (0, 0); the comparator
x, y (image units, origin at the image centre, y up) of a W x H grid of pitch p is
    x = (u - (W - 1)/2) p,   y = ((H - 1)/2 - v) p
"""

from typing import NamedTuple

import numpy as np

from ._validate import as_points
from .collinearity import project
from .errors import InputError
from .params import Eop, Iop

# [right, up, backward] -> [right, down, forward]; its own inverse.
IMAGE_TO_OPENCV = np.diag([1.0, -1.0, -1.0])


def image_frame_to_opencv_frame(v_image: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) from [right, up, backward] to OpenCV's [right, down, forward]."""
    return np.asarray(v_image, dtype=float) @ IMAGE_TO_OPENCV


def opencv_frame_to_image_frame(v_cv: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) from OpenCV's [right, down, forward] to [right, up, backward]."""
    return np.asarray(v_cv, dtype=float) @ IMAGE_TO_OPENCV


def _check_grid(width_px: int, height_px: int, pitch: float) -> None:
    if not (width_px > 0 and height_px > 0 and pitch > 0):
        raise InputError(f"pixel grid needs width, height, pitch > 0; got {width_px}, {height_px}, {pitch}")


def pixel_to_comparator(uv_px: np.ndarray, width_px: int, height_px: int, pitch: float) -> np.ndarray:
    """Pixels (N, 2) (u right, v down, first centre 0) to comparator (N, 2) (y up)."""
    _check_grid(width_px, height_px, pitch)
    uv = as_points(uv_px, 2, "pixel coordinates")
    return np.column_stack([(uv[:, 0] - (width_px - 1) / 2) * pitch,
                            ((height_px - 1) / 2 - uv[:, 1]) * pitch])


def comparator_to_pixel(xy: np.ndarray, width_px: int, height_px: int, pitch: float) -> np.ndarray:
    """Comparator (N, 2) to pixels (N, 2); inverse of ``pixel_to_comparator``."""
    _check_grid(width_px, height_px, pitch)
    xy = as_points(xy, 2, "comparator coordinates")
    return np.column_stack([xy[:, 0] / pitch + (width_px - 1) / 2,
                            (height_px - 1) / 2 - xy[:, 1] / pitch])


def opencv_camera(iop: Iop, eop: Eop, width_px: int, height_px: int,
                  pitch: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The camera in OpenCV's terms: (K_px (3, 3), R_world_to_cv (3, 3), t (3,)).

    x_cam_cv = R X + t; [u, v, 1] ~ K_px x_cam_cv. K_px = [[fx, s, u0], [0, fy, v0], [0, 0, 1]]
    with fx = cx/p, fy = cy/p, s = -alpha cx/p (y down flips the shear's sign),
    u0 = xp/p + (W-1)/2, v0 = (H-1)/2 - yp/p. Note that cv2.projectPoints and
    cv2.calibrateCamera ignore K[0, 1]: a camera with alpha != 0 has no exact equivalent
    there.
    """
    K = pixel_calibration_matrix(iop, width_px, height_px, pitch)
    R_cv = IMAGE_TO_OPENCV @ eop.R_image_to_ground.T
    return K, R_cv, -R_cv @ eop.centre


def pixel_calibration_matrix(iop: Iop, width_px: int, height_px: int, pitch: float) -> np.ndarray:
    """OpenCV's K (3, 3) in pixels of the IOP on a W x H grid of pitch ``pitch``
    (``opencv_camera``: fx = cx/p, fy = cy/p, s = -alpha cx/p, u0, v0)."""
    _check_grid(width_px, height_px, pitch)
    return np.array([
        [iop.cx / pitch, -iop.alpha * iop.cx / pitch, iop.xp / pitch + (width_px - 1) / 2],
        [0.0, iop.cy / pitch, (height_px - 1) / 2 - iop.yp / pitch],
        [0.0, 0.0, 1.0]])


def iop_from_pixel_calibration_matrix(K_px: np.ndarray, width_px: int, height_px: int, pitch: float) -> Iop:
    """The inverse of ``pixel_calibration_matrix``: the IOP (mm) of OpenCV's K (3, 3) on a
    W x H grid of pitch ``pitch``: cx = fx p, cy = fy p, alpha = -s / fx,
    xp = (u0 - (W-1)/2) p, yp = ((H-1)/2 - v0) p."""
    _check_grid(width_px, height_px, pitch)
    K = np.asarray(K_px, dtype=float)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise InputError(f"K must be a finite 3x3 matrix; got {K.tolist()}")
    fx, s, u0, fy, v0 = K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2]
    return Iop(float((u0 - (width_px - 1) / 2) * pitch), float(((height_px - 1) / 2 - v0) * pitch),
               float(fx * pitch), float(fy * pitch), float(-s / fx) if s != 0 else 0.0)


def pixel_to_comparator_matrix(width_px: int, height_px: int, pitch: float) -> np.ndarray:
    """A (3, 3): homogeneous pixels (u right, v down, first centre 0) to comparator
    coordinates (origin at the image centre, y up), ``pixel_to_comparator`` as a matrix;
    a DLT in pixels P_px becomes A P_px in the comparator."""
    _check_grid(width_px, height_px, pitch)
    return np.array([[pitch, 0.0, -(width_px - 1) / 2 * pitch],
                     [0.0, -pitch, (height_px - 1) / 2 * pitch],
                     [0.0, 0.0, 1.0]])


def in_frame(uv_px: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """(N,) bool: the pixel position lies on the image, edges included. With the first
    pixel's centre at 0 the image spans -0.5 .. W - 0.5 (and -0.5 .. H - 0.5); NaN is
    outside."""
    uv = np.asarray(uv_px, dtype=float)
    with np.errstate(invalid="ignore"):
        return ((uv[:, 0] >= -0.5) & (uv[:, 0] <= width_px - 0.5)
                & (uv[:, 1] >= -0.5) & (uv[:, 1] <= height_px - 0.5))


class PixelProjection(NamedTuple):
    uv: np.ndarray          # (N, 2) px; NaN for points behind the camera
    in_front: np.ndarray    # (N,) bool
    visible: np.ndarray     # (N,) bool: in front and on the image (``in_frame``)


def project_to_pixels(XYZ: np.ndarray, iop: Iop, eop: Eop, width_px: int, height_px: int,
                      pitch: float, dist=None) -> PixelProjection:
    """Ground points (N, 3) to pixels on a W x H grid of pitch ``pitch`` (through the lens
    distortion ``dist``, ``distortion``), with which are in front of the camera and which
    are visible (in front, imaged, i.e. not beyond the lens's fold, and inside the frame).
    The one visibility rule of dltlab: scene validation, dataset poses and ground truth use it."""
    proj = project(XYZ, iop, eop, dist)
    uv = np.full((len(proj.xy), 2), np.nan)
    ok = proj.imaged
    if ok.any():
        uv[ok] = comparator_to_pixel(proj.xy[ok], width_px, height_px, pitch)
    return PixelProjection(uv, proj.in_front, ok & in_frame(uv, width_px, height_px))
