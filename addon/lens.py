"""The thin lens of ``camera.aperture`` (pure: numpy and ``dltlab.core``), written down once.

The model is the one Cycles renders (``docs/check.md``, "Defocus: the thin lens"):

* The lens is a disc of diameter A centred on the perspective centre, in the plane through
  it perpendicular to the optical axis. A = c / N: c the principal distance (cx_mm, the
  distance Blender's ``lens`` holds), N the f-number. In ground units
  A = c_mm / (N MM_PER_GROUND_UNIT): Cycles takes ``lens * 1e-3 / (2 N)`` as the radius in
  Blender units (intern/cycles/blender/camera.cpp, ``blender_camera_from_object``), i.e. it
  treats Blender units as metres and the lens as millimetres, whatever the scene's unit
  scale. dltlab maps 1 ground unit to 1 Blender unit, and ground units are metres
  (``scene_file``'s camera fields; scene files carry no other unit), so N is the f-number of
  a lens of focal length c mm. In other ground units N is not: a field in millimetres would
  need N x 1000 for the same picture.
* The plane in focus is perpendicular to the optical axis at ``focus_distance`` s, ground
  units along the axis (Cycles: the ray through a lens point aims at the sample's chief ray
  where its camera-frame z equals the focal distance; intern/cycles/kernel/camera/camera.h,
  ``camera_sample_perspective``). Distances to the lens are depths Z along the axis too.
* Every ray through the lens meets its pixel's chief ray (the ray through the lens centre)
  on the plane in focus, so a point on that plane images where the pinhole camera puts it,
  and the truth of every target is its chief ray's projection: the pinhole camera of
  ``dltlab.core`` (``chief_ray_projection``), lens distortion included.
* A point at depth Z is seen through lens point L (offset from the centre, in the lens
  plane) at the chief-ray position of the point X + L (Z/s - 1) at the same depth: in the
  normalised image, X's pinhole image plus L (1/s - 1/Z). Over the lens that is a uniform
  disc, the blur circle, of diameter A |1/s - 1/Z| normalised, c A |1/s - 1/Z| mm on the
  sensor (``blur_diameter_mm``) and that over the pixel pitch in pixels. With cy != cx the
  circle is an ellipse in pixels (cy/cx taller); under lens distortion it is the circle
  through the distortion (``blur_circle_points`` holds both).

A physical thin lens focused at s with its sensor at the image distance v has the same blur
c A |1/s - 1/Z| with c = v, and images the chief ray with principal distance v; its focal
length is f = v s / (v + s), so its f-number f / A is N s / (v + s), below Blender's N by
v / s (0.8 % for c = 24 mm at 3 m). Cycles' lens does not change the image scale with s
(no focus breathing): the IOP is the scene's whatever the focus.
"""

import numpy as np

from .core import Eop, Iop
from .core.collinearity import camera_frame_vectors
from .core.frames import project_to_pixels

MM_PER_GROUND_UNIT = 1000.0   # ground units are metres (module docstring)


def aperture_diameter(f_number: float, principal_distance_mm: float) -> float:
    """A = c / N in ground units (the lens's principal distance c in mm)."""
    return principal_distance_mm / (f_number * MM_PER_GROUND_UNIT)


def depth(XYZ, eop: Eop) -> np.ndarray:
    """(N,) ground units: each ground point's depth along the optical axis, positive in
    front (the image frame looks down its -z)."""
    return -camera_frame_vectors(np.atleast_2d(XYZ), eop)[:, 2]


def blur_diameter_normalised(depth_ground, aperture_ground: float, focus_ground: float) -> np.ndarray:
    """The blur circle's diameter in the normalised image (unit principal distance) of a
    point at ``depth_ground``: A |1/s - 1/Z|; 0 in focus, A / s at infinity, growing
    without bound towards the lens."""
    Z = np.asarray(depth_ground, float)
    return aperture_ground * np.abs(1.0 / focus_ground - 1.0 / Z)


def blur_diameter_mm(depth_ground, f_number: float, focus_ground: float, principal_distance_mm: float) -> np.ndarray:
    """The blur circle's diameter on the sensor, mm, of a point at ``depth_ground``:
    c A |1/s - 1/Z| (module docstring)."""
    A = aperture_diameter(f_number, principal_distance_mm)
    return principal_distance_mm * blur_diameter_normalised(depth_ground, A, focus_ground)


def blur_diameter_px(depth_ground, f_number: float, focus_ground: float, iop: Iop, pitch_mm: float) -> np.ndarray:
    """The blur circle's diameter in pixels along the image's x (the aperture from cx, as
    Blender's lens): ``blur_diameter_mm`` over the pitch. Its extent along y is cy / cx of
    it; distortion is not included (``blur_circle_points`` is)."""
    return blur_diameter_mm(depth_ground, f_number, focus_ground, iop.cx) / pitch_mm


def blur_circle_points(XYZ, eop: Eop, aperture_ground: float, focus_ground: float, n: int = 16,
                       circumscribe: bool = False) -> np.ndarray:
    """(N, n, 3) ground points whose chief rays trace the edge of each point's blur circle:
    X + L (Z/s - 1) for n lens points L on the aperture's rim (module docstring). Projected
    through any camera of this pose (skew, distortion), they outline the defocused image
    of X. ``circumscribe``: the n-gon's edges touch the circle instead of its corners (the
    polygon then holds the whole disc, for a footprint)."""
    X = np.atleast_2d(np.asarray(XYZ, float))
    Z = depth(X, eop)
    r = 0.5 * aperture_ground * (Z / focus_ground - 1.0)           # signed: behind focus the image flips
    if circumscribe:
        r = r / np.cos(np.pi / n)
    t = 2 * np.pi * np.arange(n) / n
    R = eop.R_image_to_ground                                     # columns: the image frame's x, y, z in the ground
    offsets = np.cos(t)[:, None] * R[:, 0] + np.sin(t)[:, None] * R[:, 1]     # (n, 3)
    return X[:, None, :] + r[:, None, None] * offsets[None]


def chief_ray_projection(XYZ, iop: Iop, eop: Eop, width_px: int, height_px: int, pitch_mm: float, dist=None):
    """The truth of a defocused image: the pinhole projection through the lens centre
    (``core.frames.project_to_pixels``), the lens's distortion ``dist`` included."""
    return project_to_pixels(np.atleast_2d(XYZ), iop, eop, width_px, height_px, pitch_mm, dist)
