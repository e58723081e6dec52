"""Reading a rendered image."""

import cv2
import numpy as np

from ..errors import InputError


def read_image(path) -> np.ndarray:
    """A rendered PNG as float32 in 0..1 (grey)."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"cannot read image {path}")
    return as_float(img)


def as_float(img) -> np.ndarray:
    """An image as read by OpenCV (grey or BGR, 8- or 16-bit or float) as float32 grey in 0..1."""
    if img.ndim == 3:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY)
    scale = 65535.0 if img.dtype == np.uint16 else 255.0 if img.dtype == np.uint8 else 1.0
    return img.astype(np.float32) / scale
