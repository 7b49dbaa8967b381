import math

import cv2
import numpy as np
import pytest
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon_curve import DistortedLine
from horizon_bench.scenes.lines import HorizonLine
from hypothesis import given, settings
from hypothesis import strategies as st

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


def _brute_force_crossings(cam: Camera, line: HorizonLine, step_px: float = 0.004):
    """Where the distorted line enters and leaves the image, by dense sampling of the line itself.

    Points of the undistorted line are distorted directly (x_d = x (1 + k1 r^2 + k2 r^4)) and
    kept where they fall inside the image and within the undistorted radius of the image's
    farthest corner (undistorted by OpenCV; farther out the lens model folds back). Returns the
    pixel positions of the first and last inside sample of each run, and the sample spacing.
    """
    corners = np.array([[[u, v]] for u in cam.bounds[:2] for v in cam.bounds[2:]])
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-15)
    und = cv2.undistortPointsIter(corners, cam.matrix, np.array([cam.k1, cam.k2, 0, 0.0]), None, None, criteria)
    r_max = float(np.hypot(*und.reshape(-1, 2).T).max())
    t_max = r_max + 0.01  # |p(t)| >= |t| for t measured from the line's foot
    n = int(2 * t_max * 3.0 * max(cam.fx, cam.fy) / step_px)
    t = np.linspace(-t_max, t_max, n)
    x = line.foot[0] + t * line.direction[0]
    y = line.foot[1] + t * line.direction[1]
    r2 = x * x + y * y
    f = 1.0 + cam.k1 * r2 + cam.k2 * r2 * r2
    u, v = cam.fx * x * f + cam.cx, cam.fy * y * f + cam.cy
    ul, ur, vt, vb = cam.bounds
    inside = (u >= ul) & (u <= ur) & (v >= vt) & (v <= vb) & (r2 <= r_max * r_max)
    spacing = float(np.hypot(np.diff(u), np.diff(v)).max())
    edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(np.int8), [0]])))
    pairs = zip(edges[::2], edges[1::2], strict=True)
    runs = [(np.array([u[i0], v[i0]]), np.array([u[i1 - 1], v[i1 - 1]])) for i0, i1 in pairs]
    return runs, spacing


@pytest.mark.parametrize(
    ("cam", "roll_deg", "d"),
    [
        (STRONG, 0.0, 0.0),
        (STRONG, 12.0, -0.3),
        (STRONG, -70.0, 0.2),
        (WIDE, 25.0, 0.14),
        (WIDE, 0.0, -0.55),
        (WIDE, 5.0, -0.8),  # bowed through the top border: two pieces
        (WIDE, -40.0, 0.45),
        (PINCUSHION, 35.0, 0.1),
        (PINCUSHION, 0.0, -0.38),
        (Camera(480, 360, 300.0, 300.0, 239.5, 179.5, -0.3, 0.05), 0.0, -0.7),  # two pieces
    ],
)
def test_limits_match_a_dense_sampling_to_a_hundredth_of_a_pixel(cam, roll_deg, d):
    line = HorizonLine.from_roll_pitch(math.radians(roll_deg), math.atan(d))
    curve = DistortedLine.from_line(cam, line)
    runs, spacing = _brute_force_crossings(cam, line)
    assert spacing < 0.005  # px between samples: the sampling's own error
    limits = curve.limits()
    assert len(limits) == len(runs) >= 1
    for (t0, t1), (first, last) in zip(limits, runs, strict=True):
        assert np.hypot(*(np.array(curve.pixel(t0)) - first)) < 0.01
        assert np.hypot(*(np.array(curve.pixel(t1)) - last)) < 0.01
