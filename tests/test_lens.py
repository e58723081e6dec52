"""The thin lens of camera.aperture (``dltlab.lens``): the blur circle against values worked
by hand and its limits, and the blur-circle points against the formula through a camera."""

import numpy as np
import pytest

from dltlab import lens
from dltlab.core import Eop, Iop
from dltlab.core.frames import project_to_pixels


def test_the_aperture_is_the_principal_distance_over_the_f_number_in_metres():
    # 50 mm at f/2: 25 mm across, 0.025 ground units (metres)
    assert lens.aperture_diameter(2.0, 50.0) == pytest.approx(0.025, rel=1e-15)


def test_the_blur_circle_against_hand_worked_values():
    # c = 24 mm, f/1 (A = 0.024 m), focused at 3 m, a point 5 m deep:
    # b = 24 mm * 0.024 m * |1/3 - 1/5| / m = 0.0768 mm, 1.92 px at 0.04 mm a pixel
    assert lens.blur_diameter_mm(5.0, 1.0, 3.0, 24.0) == pytest.approx(0.0768, rel=1e-12)
    iop = Iop(0.2, -0.1, 24.0, 24.3, 0.0)
    assert lens.blur_diameter_px(5.0, 1.0, 3.0, iop, 0.04) == pytest.approx(1.92, rel=1e-12)
    # in front of the plane in focus as behind it: 2 m deep, |1/3 - 1/2| = 1/6 -> 0.096 mm
    assert lens.blur_diameter_mm(2.0, 1.0, 3.0, 24.0) == pytest.approx(0.096, rel=1e-12)
    # 100 mm at f/4 focused at 10 m, a point at 20 m: 100 * 0.025 * 0.05 = 0.125 mm
    assert lens.blur_diameter_mm(20.0, 4.0, 10.0, 100.0) == pytest.approx(0.125, rel=1e-12)


def test_the_limits_in_focus_stopped_down_and_at_infinity():
    assert lens.blur_diameter_mm(3.0, 1.0, 3.0, 24.0) == 0.0                      # in focus
    b = lens.blur_diameter_mm(5.0, np.array([1.0, 1e3, 1e9]), 3.0, 24.0)
    assert np.all(np.diff(b) < 0) and b[-1] < 1e-9                                # N -> infinity: 0
    far = lens.blur_diameter_mm(1e12, 2.0, 3.0, 24.0)                             # Z -> infinity: c A / s
    assert far == pytest.approx(24.0 * 0.012 / 3.0, rel=1e-9)
    near = lens.blur_diameter_mm(np.array([1.0, 0.1, 0.01]), 2.0, 3.0, 24.0)
    assert np.all(np.diff(near) > 0)                                              # grows towards the lens


def test_depth_is_along_the_optical_axis():
    eop = Eop.from_degrees(1.0, 2.0, 10.0, 20.0, -15.0, 40.0)
    R = eop.R_image_to_ground
    X = eop.centre - 7.0 * R[:, 2] + 3.0 * R[:, 0] - 2.0 * R[:, 1]               # 7 deep, off the axis
    assert lens.depth(X, eop)[0] == pytest.approx(7.0, rel=1e-12)


@pytest.mark.parametrize("dist", [None, {"k1": -0.12, "k2": 0.03, "p1": 4e-4}], ids=["pinhole", "distorted"])
def test_the_blur_circle_points_ring_the_blur_circle_in_pixels(dist):
    """Without distortion the ring is the blur circle, radius b/2 px (cy/cx taller), about
    the chief ray's projection; with it, the ring's mean radius is the circle's through the
    distortion's local scale, to first order."""
    from dltlab.core.distortion import Distortion

    d = None if dist is None else Distortion(**dist)
    iop = Iop(0.2, -0.1, 24.0, 24.3, 0.0)
    eop = Eop.from_degrees(0.3, -0.2, 6.0, 5.0, -3.0, 15.0)
    W, H, p = 640, 480, 0.04
    X = np.array([[-1.2, 0.6, 0.5], [0.4, -0.3, 0.0], [1.5, 1.0, 1.0]])
    Z = lens.depth(X, eop)
    A, s = lens.aperture_diameter(0.8, iop.cx), 3.0
    ring = lens.blur_circle_points(X, eop, A, s, n=64)
    uv = project_to_pixels(ring.reshape(-1, 3), iop, eop, W, H, p, d).uv.reshape(3, 64, 2)
    centre = lens.chief_ray_projection(X, iop, eop, W, H, p, d).uv
    r_px = lens.blur_diameter_px(Z, 0.8, s, iop, p) / 2
    assert np.all(r_px > 1.0)                                                     # a few pixels: a real test
    off = uv - centre[:, None]
    if d is None:
        np.testing.assert_allclose(off.mean(1), 0.0, atol=1e-9)
        # an ellipse of semi-axes r (x) and r cy/cx (y)
        q = (off[..., 0] / r_px[:, None]) ** 2 + (off[..., 1] / (r_px[:, None] * iop.cy / iop.cx)) ** 2
        np.testing.assert_allclose(q, 1.0, rtol=1e-9)
    else:
        from dltlab.core.distortion import distort_jacobian

        xy_n = project_to_pixels(X, iop, eop, W, H, p).uv          # undistorted pixels ...
        n = np.column_stack([(xy_n[:, 0] - (W - 1) / 2 - iop.xp / p) / (iop.cx / p),
                             (xy_n[:, 1] - (H - 1) / 2 + iop.yp / p) / (iop.cy / p)])   # ... normalised (y down)
        J = distort_jacobian(n, d)
        scale = np.sqrt(np.abs(np.linalg.det(J)))
        mean_r = np.linalg.norm(off * [1, iop.cx / iop.cy], axis=2).mean(1)
        np.testing.assert_allclose(mean_r, r_px * scale, rtol=1e-3)              # measured: 1.6e-4 at most
        assert np.abs(scale - 1).max() > 0.02                                      # the lens did scale them


def test_circumscribed_points_hold_the_circle():
    eop = Eop.from_degrees(0.0, 0.0, 6.0, 0.0, 0.0, 0.0)
    X = np.array([[0.0, 0.0, 0.0]])
    r_in = np.linalg.norm(lens.blur_circle_points(X, eop, 0.03, 3.0, 16)[0] - X, axis=1)
    r_out = np.linalg.norm(lens.blur_circle_points(X, eop, 0.03, 3.0, 16, circumscribe=True)[0] - X, axis=1)
    # the circle: 0.015 (6/3 - 1) = 0.015 ground units at the point's depth
    np.testing.assert_allclose(r_in, 0.015, rtol=1e-12)
    np.testing.assert_allclose(r_out * np.cos(np.pi / 16), 0.015, rtol=1e-12)
