"""dltlab.detect.edges: sub-pixel step positions, line fits and intersections."""

from math import erf

import numpy as np
import pytest
from detect_synthetic import finish, polygon_coverage

from dltlab.detect.edges import MIN_STEP_CONTRAST, fit_line, intersect_lines, sample_profiles, step_edges

STEP = 0.05     # PROFILE_STEP_PX of dltlab.detect.aruco
REACH = 3.0     # profile half-length (px); the step's position is measured from -REACH
_erf = np.vectorize(erf)


def _offsets():
    return np.arange(-REACH, REACH + 1e-9, STEP)


def _erf_steps(edge, sigma, lo, hi):
    """Profiles (P, S): a step from lo to hi at ``edge`` blurred by a Gaussian of ``sigma``
    px, sampled exactly at the offsets."""
    t = _offsets()[None]
    return lo[:, None] + (hi - lo)[:, None] * 0.5 * (1 + _erf((t - edge[:, None]) / (sigma[:, None] * np.sqrt(2))))


def _box_steps(edge, width, lo, hi):
    """Profiles (P, S): a step box-filtered by a pixel of ``width`` px (a linear ramp)."""
    t = _offsets()[None]
    return lo[:, None] + (hi - lo)[:, None] * np.clip((t - edge[:, None]) / width[:, None] + 0.5, 0, 1)


@pytest.mark.parametrize("kind", ["erf", "box"])
def test_step_positions_are_the_true_edges(kind):
    rng = np.random.default_rng({"erf": 41, "box": 42}[kind])
    n = 300
    edge = rng.uniform(-0.5, 0.5, n)            # where a corner's first guess puts it: near the middle
    lo = rng.uniform(0.0, 0.2, n)
    hi = lo + rng.uniform(MIN_STEP_CONTRAST + 0.05, 0.8, n)
    if kind == "erf":
        prof = _erf_steps(edge, rng.uniform(0.3, 0.6, n), lo, hi)
    else:
        prof = _box_steps(edge, rng.uniform(0.5, 1.5, n), lo, hi)
    x = step_edges(prof, STEP) - REACH
    # The area rule is exact for a symmetric blur that has settled inside the plateaus
    # (the first and last 1/8 of the profile: 0.75 px of 6 px), up to the trapezoid rule.
    # Measured: erf <= 6e-4 px (the tail left 1.75 px = 2.9 sigma from the edge when
    # sigma = 0.6 biases the dark and bright levels), ramp <= 4.4e-4 px (the trapezoid
    # rule across the ramp's two kinks, which fall between samples). The bound is the
    # issue's 1e-3 px; a step found to the nearest sample would be off by up to 0.025 px.
    np.testing.assert_array_less(np.abs(x - edge), 1e-3)


def test_step_positions_do_not_depend_on_the_sample_phase():
    """Edges moved through one sampling step in 1/20 steps: the error is the same at every
    phase of the samples."""
    rng = np.random.default_rng(43)
    for _ in range(10):
        e0 = rng.uniform(-0.4, 0.4)
        edge = e0 + np.arange(20) * STEP / 20
        sigma = np.full(20, rng.uniform(0.3, 0.6))
        lo = np.full(20, rng.uniform(0, 0.2))
        hi = lo + rng.uniform(0.4, 0.8)
        err = step_edges(_erf_steps(edge, sigma, lo, hi), STEP) - REACH - edge
        assert np.abs(err).max() < 1e-3
        # measured: |err| <= 6e-5 px, spread over the phases <= 2.2e-5 px (the plateau
        # tails change as the edge moves); an error locked to the sample grid (a step
        # quantized to the 0.05 px samples: up to 0.025 px) would show here
        assert np.ptp(err) < 1e-4


def test_low_contrast_and_wrong_way_steps_give_nan():
    rng = np.random.default_rng(44)
    n = 40
    edge = rng.uniform(-0.5, 0.5, n)
    sigma = np.full(n, 0.5)
    lo = rng.uniform(0, 0.3, n)
    contrast = np.where(np.arange(n) % 2 == 0, MIN_STEP_CONTRAST - 0.05, MIN_STEP_CONTRAST + 0.05)
    prof = _erf_steps(edge, sigma, lo, lo + contrast)
    prof[-1] = 0.4                                     # flat: no step at all
    prof[-3] = prof[-3, ::-1]                          # bright to dark: not the marker's step
    x = step_edges(prof, STEP)
    low = contrast < MIN_STEP_CONTRAST
    low[[-1, -3]] = True
    assert np.all(np.isnan(x[low]))
    assert np.all(np.isfinite(x[~low]))
    np.testing.assert_array_less(np.abs(x[~low] - REACH - edge[~low]), 1e-3)


@pytest.mark.parametrize("blur", [0.0, 0.5])
def test_a_rendered_straight_edge_is_found_by_its_profiles(blur):
    """A half-plane at a random angle and sub-pixel offset, area-anti-aliased (and blurred):
    bilinear profiles along its normal, their steps, and the line through them."""
    rng = np.random.default_rng(45 + int(10 * blur))
    for _ in range(20):
        ang = rng.uniform(-np.pi, np.pi)
        n = np.array([np.cos(ang), np.sin(ang)])       # dark -> bright
        t = np.array([-n[1], n[0]])
        p0 = np.array([40.0, 40.0]) + rng.uniform(-0.5, 0.5, 2)
        big = 200.0
        img = finish(polygon_coverage((80, 80), [p0 - big * t, p0 + big * t,
                                                 p0 + big * (n + t), p0 + big * (n - t)]), blur)
        base = p0[None] + np.linspace(-20, 20, 41)[:, None] * t[None] + rng.uniform(-0.5, 0.5) * n
        x = step_edges(sample_profiles(img, base, n, _offsets()), STEP)
        assert np.all(np.isfinite(x))
        m, d = fit_line(base + (x - REACH)[:, None] * n[None])
        # A single bilinear profile across an oblique edge is off by up to 0.06 px (the
        # bilinear interpolant is not a function of the normal distance alone); the error
        # alternates along the edge, and the line through 41 profiles is within 0.004 px
        # (measured, 30 random edges) and 2e-4 rad.
        assert abs((m - p0) @ n) < 0.01
        assert abs(d @ n) < 1e-3


def test_fit_line_through_exact_points():
    rng = np.random.default_rng(46)
    for _ in range(50):
        p = rng.uniform(-100, 100, 2)
        a = rng.uniform(-np.pi, np.pi)
        d = np.array([np.cos(a), np.sin(a)])
        s = rng.uniform(-50, 50, int(rng.integers(2, 30)))
        m, u = fit_line(p + s[:, None] * d)
        assert abs(np.linalg.norm(u) - 1) < 1e-12
        assert abs(u[0] * d[1] - u[1] * d[0]) < 1e-9            # parallel (either sign)
        assert abs((m - p) @ np.array([-d[1], d[0]])) < 1e-9     # m on the line


def test_intersect_lines():
    rng = np.random.default_rng(47)
    for _ in range(50):
        x = rng.uniform(-100, 100, 2)
        a1 = rng.uniform(-np.pi, np.pi)
        a2 = a1 + rng.choice([-1, 1]) * rng.uniform(np.radians(5), np.radians(175))
        d1 = rng.uniform(0.5, 20) * np.array([np.cos(a1), np.sin(a1)])     # not unit
        d2 = rng.uniform(0.5, 20) * np.array([np.cos(a2), np.sin(a2)])
        p1 = x + rng.uniform(-50, 50) * d1
        p2 = x + rng.uniform(-50, 50) * d2
        np.testing.assert_allclose(intersect_lines(p1, d1, p2, d2), x, atol=1e-9)
    d = np.array([0.6, 0.8])
    assert intersect_lines(np.zeros(2), d, np.array([1.0, 0.0]), -2.5 * d) is None   # parallel
    assert intersect_lines(np.zeros(2), d, 3 * d, d) is None                         # one line
