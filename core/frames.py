"""Named conversions between the photogrammetric, pixel and OpenCV conventions.

Image frame (photogrammetric, also Blender's camera frame):
    [+x, +y, +z] == [right, up, backward]
OpenCV camera frame:
    [+x, +y, +z] == [right, down, forward]
Pixel grid (OpenCV): u right, v down, the first pixel's centre at (0, 0); the comparator
x, y (image units, origin at the image centre, y up) of a W x H grid of pitch p is
    x = (u - (W - 1)/2) p,   y = ((H - 1)/2 - v) p
"""

import numpy as np

from ._validate import as_points
from .errors import InputError
from .params import Eop, Iop

# [right, up, backward] -> [right, down, forward]; its own inverse.
IMAGE_TO_OPENCV = np.diag([1.0, -1.0, -1.0])


def image_frame_to_opencv_frame(v_image):
    """Vectors (..., 3) from [right, up, backward] to OpenCV's [right, down, forward]."""
    return np.asarray(v_image, dtype=float) @ IMAGE_TO_OPENCV


def opencv_frame_to_image_frame(v_cv):
    """Vectors (..., 3) from OpenCV's [right, down, forward] to [right, up, backward]."""
    return np.asarray(v_cv, dtype=float) @ IMAGE_TO_OPENCV


def _check_grid(width_px, height_px, pitch):
    if not (width_px > 0 and height_px > 0 and pitch > 0):
        raise InputError(f"pixel grid needs width, height, pitch > 0; got {width_px}, {height_px}, {pitch}")


def pixel_to_comparator(uv_px, width_px, height_px, pitch):
    """Pixels (N, 2) (u right, v down, first centre 0) to comparator (N, 2) (y up)."""
    _check_grid(width_px, height_px, pitch)
    uv = as_points(uv_px, 2, "pixel coordinates")
    return np.column_stack([(uv[:, 0] - (width_px - 1) / 2) * pitch,
                            ((height_px - 1) / 2 - uv[:, 1]) * pitch])


def comparator_to_pixel(xy, width_px, height_px, pitch):
    """Comparator (N, 2) to pixels (N, 2); inverse of ``pixel_to_comparator``."""
    _check_grid(width_px, height_px, pitch)
    xy = as_points(xy, 2, "comparator coordinates")
    return np.column_stack([xy[:, 0] / pitch + (width_px - 1) / 2,
                            (height_px - 1) / 2 - xy[:, 1] / pitch])


def opencv_camera(iop: Iop, eop: Eop, width_px, height_px, pitch):
    """The camera in OpenCV's terms: (K_px (3, 3), R_world_to_cv (3, 3), t (3,)).

    x_cam_cv = R X + t; [u, v, 1] ~ K_px x_cam_cv. K_px = [[fx, s, u0], [0, fy, v0], [0, 0, 1]]
    with fx = cx/p, fy = cy/p, s = -alpha cx/p (y down flips the shear's sign),
    u0 = xp/p + (W-1)/2, v0 = (H-1)/2 - yp/p. Note that cv2.projectPoints and
    cv2.calibrateCamera ignore K[0, 1]: a camera with alpha != 0 has no exact equivalent
    there.
    """
    _check_grid(width_px, height_px, pitch)
    K = np.array([
        [iop.cx / pitch, -iop.alpha * iop.cx / pitch, iop.xp / pitch + (width_px - 1) / 2],
        [0.0, iop.cy / pitch, (height_px - 1) / 2 - iop.yp / pitch],
        [0.0, 0.0, 1.0]])
    R_cv = IMAGE_TO_OPENCV @ eop.R_image_to_ground.T
    return K, R_cv, -R_cv @ eop.centre
