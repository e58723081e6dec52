"""Where a target is detected in an image (pure: OpenCV and numpy, no bpy).

Pixels: u right, v down, the first pixel's centre at 0 (OpenCV's convention,
``dltlab.core.frames``).

* ``image``     a rendered PNG as float32 grey in 0..1;
* ``blobs``     bright components and their intensity-weighted centroids;
* ``matching``  blobs to targets by predicted position;
* ``discs``     disc targets: blobs, matched in two passes;
* ``edges``     sub-pixel step edges and straight-line fits;
* ``aruco``     ArUco markers: ids, edge-fitted corners, whole-pattern alignment (ECC);
* ``detections`` the result: matched ids and pixels, and what was not used and why.
"""

from .aruco import detect_aruco
from .detections import Detections
from .discs import detect_discs
from .image import read_image

__all__ = ["Detections", "detect_aruco", "detect_discs", "read_image"]
