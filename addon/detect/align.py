"""Aligning an ideal pattern to the image: ``cv2.findTransformECC`` with a homography (pure).

The warp maps template pixels (centres at integers, as OpenCV has them) to image pixels
(the first pixel's centre at 0). Used for markers (``aruco``) and board corners
(``charuco``)."""

import cv2
import numpy as np


def align_homography(template, img, H0, iterations, eps, mask=None):
    """The refined homography (3, 3) from ``H0``, or None where ECC fails. Image pixels
    where ``mask`` is 0 are left out."""
    try:
        _, H = cv2.findTransformECC(template, img, np.asarray(H0, np.float32), cv2.MOTION_HOMOGRAPHY,
                                    (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, iterations, eps), mask, 1)
    except cv2.error:
        return None
    return H.astype(np.float64)


def apply(H, x, y):
    """The image (2,) of the template point (x, y) under H."""
    c = H @ np.array([x, y, 1.0])
    return c[:2] / c[2]
