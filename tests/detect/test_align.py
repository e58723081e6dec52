"""ECC on a crop around the template's start gives what ECC on the whole frame gives."""

import cv2
import numpy as np
from detect_synthetic import DICTIONARY, marker_image, random_homography

from dltlab.detect.align import align_homography, apply

CELLS = 6


def _template(marker_id, k=8):
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))
    T = np.pad(cv2.aruco.generateImageMarker(d, marker_id, CELLS * k, borderBits=1), k, constant_values=255)
    return np.pad(T.astype(np.float32) / 255.0, k, constant_values=0.0)


def test_crop_and_whole_frame_agree():
    rng = np.random.default_rng(11)
    H = random_homography(rng, (600.0, 400.0), 70.0, CELLS, 0.05)
    img, centres, corners = marker_image((800, 1200), [(17, H)], blur=0.5)
    img = img.astype(np.float32)
    T = _template(17)
    n, b = T.shape[0], 16
    src = np.array([[b, b], [n - b, b], [n - b, n - b], [b, n - b]], np.float32) - 0.5
    H0 = cv2.getPerspectiveTransform(src, (corners[0] + rng.uniform(-0.4, 0.4, (4, 2))).astype(np.float32))
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 1e-6)
    _, whole = cv2.findTransformECC(T, img, H0.astype(np.float32), cv2.MOTION_HOMOGRAPHY, crit, None, 1)
    mine = align_homography(T, img, H0, 30, 1e-6)
    c = (n - 1) / 2
    # not to the last digit: OpenCV keeps the warp in float32 and stops on the size of its
    # update, both of which depend on where the frame's origin is (seen: 0.002 px)
    assert np.linalg.norm(apply(mine, c, c) - apply(whole.astype(np.float64), c, c)) < 0.005
    assert np.linalg.norm(apply(mine, c, c) - centres[0]) < 0.02


def test_a_mask_function_gets_the_crop_box():
    rng = np.random.default_rng(12)
    H = random_homography(rng, (300.0, 200.0), 60.0, CELLS, 0.05)
    img, _, corners = marker_image((400, 600), [(5, H)], blur=0.5)
    T = _template(5)
    n, b = T.shape[0], 16
    src = np.array([[b, b], [n - b, b], [n - b, n - b], [b, n - b]], np.float32) - 0.5
    H0 = cv2.getPerspectiveTransform(src, corners[0].astype(np.float32))
    boxes = []

    def mask(box):
        boxes.append(box)
        x0, y0, x1, y1 = box
        return np.full((y1 - y0, x1 - x0), 255, np.uint8)

    assert align_homography(T, img.astype(np.float32), H0, 10, 1e-6, mask) is not None
    (x0, y0, x1, y1), = boxes
    assert 0 <= x0 < corners[0][:, 0].min() and corners[0][:, 0].max() < x1 <= 600
    assert 0 <= y0 < corners[0][:, 1].min() and corners[0][:, 1].max() < y1 <= 400
