"""overlay.png: detections (circles), ids and residual vectors (detected - true,
magnified by a power of ten) on the render (pure)."""

import math

import cv2
import numpy as np

from ..atomic import write_with
from ..errors import SetupError

MAX_ARROW_PX = 40.0        # the largest residual is drawn at most this long
DISPLAY_GAIN = 0.6         # the render is dimmed so the marks stand out
PX_PER_LINE_WIDTH = 1500   # line widths and fonts grow by 1 per this many pixels of image size


def overlay(img, ids, uv_detected, uv_true, path, max_arrow_px=MAX_ARROW_PX):
    """Detections (circles), ids and residual vectors (detected - true, magnified) on the render."""
    disp = np.clip(np.sqrt(np.clip(img, 0, 1)) * 255 * DISPLAY_GAIN, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(disp, cv2.COLOR_GRAY2BGR)
    H, W = img.shape
    res = np.asarray(uv_detected) - np.asarray(uv_true)
    biggest = float(np.linalg.norm(res, axis=1).max()) if len(res) else 0.0
    factor = 10 ** math.floor(math.log10(max_arrow_px / biggest)) if biggest > 0 else 1.0
    scale = max(1, round(max(H, W) / PX_PER_LINE_WIDTH))
    for pid, d, r in zip(ids, uv_detected, res):
        p = (int(round(d[0])), int(round(d[1])))
        cv2.circle(rgb, p, 6 * scale, (0, 255, 0), scale, cv2.LINE_AA)
        tip = (int(round(d[0] + factor * r[0])), int(round(d[1] + factor * r[1])))
        cv2.arrowedLine(rgb, p, tip, (0, 0, 255), scale, cv2.LINE_AA, tipLength=0.2)
        cv2.putText(rgb, str(pid), (p[0] + 8 * scale, p[1] - 8 * scale), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5 * scale, (255, 255, 0), scale, cv2.LINE_AA)
    cv2.putText(rgb, f"residual vectors (detected - true) x{factor:g}", (20 * scale, 40 * scale),
                cv2.FONT_HERSHEY_SIMPLEX, 0.8 * scale, (0, 0, 255), 2 * scale, cv2.LINE_AA)

    def write(tmp):
        if not cv2.imwrite(str(tmp), rgb, [cv2.IMWRITE_PNG_COMPRESSION, 1]):  # fast: it is a preview
            raise SetupError(f"OpenCV cannot write the PNG {tmp}")
    write_with(path, write)
    return factor
