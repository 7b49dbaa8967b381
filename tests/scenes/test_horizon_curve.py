import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenes.camera import Camera
from scenes.horizon_curve import DistortedLine
from scenes.lines import HorizonLine

STRONG = Camera.from_fov(1280, 960, 60.0, -0.35, 0.12)
WIDE = Camera(1920, 1080, 880.0, 880.0, 959.5, 539.5, -0.22, 0.03)
PINCUSHION = Camera.from_fov(1280, 960, 60.0, 0.2, 0.05)


@settings(max_examples=100, deadline=None)
@given(st.floats(-60, 60), st.floats(-0.6, 0.6), st.sampled_from([STRONG, WIDE, PINCUSHION]))
def test_polynomial_equals_direct_distortion(roll_deg, d, cam):
    line = HorizonLine.from_roll_pitch(math.radians(roll_deg), math.atan(d))
    curve = DistortedLine.from_line(cam, line)
    t = np.linspace(-2.0, 2.0, 401)
    p = line.foot[:, None] + t * line.direction[:, None]
    xd, yd = cam.distort(p[0], p[1])
    x_poly, y_poly = curve.normalized(t)
    np.testing.assert_allclose(x_poly, xd, atol=1e-9, rtol=0)
    np.testing.assert_allclose(y_poly, yd, atol=1e-9, rtol=0)


def test_tangent_matches_finite_difference():
    line = HorizonLine.from_roll_pitch(math.radians(12.0), math.radians(-4.0))
    curve = DistortedLine.from_line(STRONG, line)
    t = np.linspace(-0.6, 0.6, 50)
    h = 1e-6
    du, dv = curve.tangent(t)
    u1, v1 = curve.pixel(t + h)
    u0, v0 = curve.pixel(t - h)
    np.testing.assert_allclose(du, (u1 - u0) / (2 * h), rtol=1e-6)
    np.testing.assert_allclose(dv, (v1 - v0) / (2 * h), rtol=1e-6)


@settings(max_examples=150, deadline=None)
@given(st.floats(-80, 80), st.floats(-0.8, 0.8), st.sampled_from([STRONG, WIDE, PINCUSHION]))
def test_limits_land_on_the_borders(roll_deg, d, cam):
    line = HorizonLine.from_roll_pitch(math.radians(roll_deg), math.atan(d))
    curve = DistortedLine.from_line(cam, line)
    ul, ur, vt, vb = cam.bounds
    for t0, t1 in curve.limits():
        for t in (t0, t1):
            u, v = curve.pixel(t)
            on_border = min(abs(u - ul), abs(u - ur), abs(v - vt), abs(v - vb))
            assert on_border < 1e-6
        # Strictly inside between the limits.
        u, v = curve.pixel(np.linspace(t0, t1, 200)[1:-1])
        assert cam.contains(u, v, tol=1e-6).all()


def test_limits_cover_every_inside_point():
    line = HorizonLine.from_roll_pitch(math.radians(25.0), math.radians(8.0))
    curve = DistortedLine.from_line(WIDE, line)
    r_max = WIDE.undistorted_corner_radius()
    t = np.linspace(-3, 3, 200001)
    u, v = curve.pixel(t)
    p = line.foot[:, None] + t * line.direction[:, None]
    inside = WIDE.contains(u, v) & (np.hypot(*p) <= r_max)
    covered = np.zeros_like(inside)
    for t0, t1 in curve.limits():
        covered |= (t >= t0) & (t <= t1)
    assert inside.any()
    assert not (inside & ~covered).any()


def test_level_line_spans_the_image():
    cam = Camera.from_fov(1280, 960, 60.0)
    curve = DistortedLine.from_line(cam, HorizonLine(0.0, 1.0, 0.0))
    ((t0, t1),) = curve.limits()
    assert curve.pixel(t0) == pytest.approx((-0.5, 479.5))
    assert curve.pixel(t1) == pytest.approx((1279.5, 479.5))


def test_line_outside_the_image_has_no_limits():
    cam = Camera.from_fov(1280, 960, 60.0, -0.1, 0.02)
    curve = DistortedLine.from_line(cam, HorizonLine(0.0, 1.0, 1.5))  # 56 deg below the axis
    assert curve.limits() == []
    assert curve.polyline() == []
