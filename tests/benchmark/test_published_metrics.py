"""The published scores against plain re-implementations written from the procedures' descriptions."""

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.metrics import auc_hlw
from horizon_bench.benchmark.published_metrics import (
    auc_published,
    gravity_angle_deg,
    hesse_distance_px,
    hesse_error_px,
    line_angle_error_deg,
    public_pass,
    public_summary,
    signed_border_error,
    smd_errors,
)
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line


def reference_auc(errors, cutoff=0.25):
    """The published HLW procedure, step by step as its evaluation code does it."""
    values = sorted(float(e) for e in errors)
    n = len(values)
    points = []
    mid = 1.0
    for i, v in enumerate(values):
        frac = (i + 1) / n
        points.append((v, frac))
        if i > 0:
            last = values[i - 1]
            if last < cutoff < v:
                mid = (last * points[i - 1][1] + v * frac) / (v + last)
    points.append((cutoff, 1.0) if points[-1][0] < cutoff else (cutoff, mid))
    points.sort(key=lambda p: p[0])
    kept = [p for p in points if p[0] <= cutoff]
    area = 0.0
    for (x0, y0), (x1, y1) in itertools.pairwise(kept):
        area += (x1 - x0) * (y0 + y1) / 2.0
    return area / cutoff


@pytest.mark.parametrize("n", [1, 2, 5, 16, 100, 1000])
def test_published_auc_equals_the_reference_on_random_errors(n):
    gen = np.random.default_rng(n)
    for trial in range(30):
        scale = [0.02, 0.1, 0.3][trial % 3]
        errors = np.abs(gen.normal(0.0, scale, n))
        if n > 1 and not np.any(errors <= 0.25):
            continue  # the published code cannot integrate a curve of one point
        assert auc_published(errors) == pytest.approx(reference_auc(errors), abs=1e-12)


def test_published_auc_on_edge_cases():
    assert auc_published([0.0, 0.0]) == pytest.approx(reference_auc([0.0, 0.0]))
    exact = [0.05, 0.25, 0.4]  # one error exactly at the cut-off: no straddling pair
    assert auc_published(exact) == pytest.approx(reference_auc(exact))
    ties = [0.1, 0.1, 0.1, 0.3, 0.3]
    assert auc_published(ties) == pytest.approx(reference_auc(ties))
    assert auc_published([0.3, 0.5]) == 0.0
    assert math.isnan(auc_published([]))
    # One error at 0.1 of 0.25: the curve is (0.1, 1) to (0.25, 1), area 0.6.
    assert auc_published([0.1]) == pytest.approx(0.6)


def test_a_miss_earns_nothing_and_lowers_the_auc():
    errors = np.array([0.01, 0.05, 0.1, 0.2])
    with_miss = np.append(errors, np.nan)
    assert auc_published(with_miss) < auc_published(errors)
    # The miss is the straddling neighbour: the curve closes at the fraction below (4/5).
    x = np.array([0.01, 0.05, 0.1, 0.2, 0.25])
    y = np.array([0.2, 0.4, 0.6, 0.8, 0.8])
    assert auc_published(with_miss) == pytest.approx(np.sum(np.diff(x) * (y[1:] + y[:-1]) / 2) / 0.25)
    assert auc_published([np.inf, np.nan]) == 0.0


def test_published_and_exact_auc_differ_by_at_most_about_half_a_step():
    gen = np.random.default_rng(7)
    gaps = []
    for _ in range(200):
        e = np.abs(gen.normal(0.0, 0.08, 16))
        gaps.append(auc_published(e) - auc_hlw(e))
    gaps = np.array(gaps)
    assert gaps.min() > 0.0  # the published procedure is the larger
    assert gaps.max() < 1.0 / 16  # a trapezoid over each step adds at most half a step
    assert gaps.mean() > 0.01  # and the difference is not negligible on 16 frames


def _line(camera, pitch, roll, mount=Mount()):
    return flat_horizon_line(camera_down(Attitude(0.0, pitch, roll), mount))


def test_smd_errors_are_the_shift_and_turn_put_in():
    cam = Camera(1920, 1080, 1500.0, 1500.0, 959.5, 539.5)
    truth = _line(cam, 2.0, 3.0)
    # Build the detection in pixels: the true line through the centre column, moved down by 7 px
    # and turned counter-clockwise by 1.5 deg on screen (rows grow downwards), then back to
    # normalized coordinates.
    u = 959.5
    v_true = cam.cy + cam.fy * (truth.d - truth.nx * (u - cam.cx) / cam.fx) / truth.ny
    angle = -math.atan2(truth.nx / cam.fx, truth.ny / cam.fy) - math.radians(1.5)
    p = np.array([u, v_true + 7.0])
    q = p + 100.0 * np.array([math.cos(angle), math.sin(angle)])
    x0, y0 = cam.pixel_to_normalized(*p)
    x1, y1 = cam.pixel_to_normalized(*q)
    n = np.array([-(y1 - y0), x1 - x0])
    n /= np.linalg.norm(n)
    det = np.array([[n[0], n[1], n[0] * x0 + n[1] * y0]])
    pos, ang = smd_errors(cam, det, np.array([[truth.nx, truth.ny, truth.d]]))
    assert pos[0] == pytest.approx(7.0, abs=1e-9)
    assert ang[0] == pytest.approx(1.5, abs=1e-9)
    # A line with the opposite orientation is the same line: no angle error.
    _, ang_flip = smd_errors(cam, -det, det)
    assert ang_flip[0] == pytest.approx(0.0, abs=1e-9)


def test_signed_border_error_is_hlw_error_with_a_sign():
    cam = Camera(640, 480, 500.0, 500.0, 319.5, 239.5)
    truth = _line(cam, 0.0, 0.0)
    lower = _line(cam, -1.0, 0.0)  # the horizon of a nose-down camera lies higher: smaller row
    t = np.array([[truth.nx, truth.ny, truth.d]])
    d = np.array([[lower.nx, lower.ny, lower.d]])
    expected = -500.0 * math.tan(math.radians(1.0)) / 480
    assert signed_border_error(cam, d, t)[0] == pytest.approx(expected, rel=1e-9)


def test_gravity_angle_is_the_attitude_difference():
    cam = Camera(640, 480, 500.0, 500.0, 319.5, 239.5)
    a, b = _line(cam, 1.0, 5.0), _line(cam, 3.5, 5.0)
    angle = gravity_angle_deg(np.array([[a.nx, a.ny, a.d]]), np.array([[b.nx, b.ny, b.d]]))
    assert angle[0] == pytest.approx(2.5, abs=1e-9)


def _through(cam, p, q):
    """The line through ideal pixels p and q as (nx, ny, d) in normalized coordinates, written out by
    hand (not through the camera's methods): x = (u - cx) / fx, the normal perpendicular to q - p."""
    x0, y0 = (p[0] - cam.cx) / cam.fx, (p[1] - cam.cy) / cam.fy
    x1, y1 = (q[0] - cam.cx) / cam.fx, (q[1] - cam.cy) / cam.fy
    n = np.array([-(y1 - y0), x1 - x0])
    n /= np.linalg.norm(n)
    return np.array([n[0], n[1], n[0] * x0 + n[1] * y0])


def _ref_angle(p, q, r, s):
    """The angle between the undirected lines pq and rs (pixels), degrees, from their directions."""
    a, b = np.subtract(q, p), np.subtract(s, r)
    c = abs(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(min(1.0, c)))


def _ref_rho(p, q):
    """Distance of the origin (0, 0) from the line pq: twice the triangle's area over the base."""
    a = np.subtract(q, p)
    return abs(a[0] * p[1] - a[1] * p[0]) / np.linalg.norm(a)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_angle_and_hesse_errors_against_hand_geometry(seed):
    # fx != fy and a distorted camera: the errors live in the ideal image, in pixels.
    cam = Camera(640, 480, 520.0, 470.0, 318.0, 243.0, k1=-0.2, k2=0.05)
    gen = np.random.default_rng(seed)
    for _ in range(20):
        pts = gen.uniform([-50, -50], [690, 530], (4, 2))
        det, truth = _through(cam, pts[0], pts[1]), _through(cam, pts[2], pts[3])
        if gen.random() < 0.5:
            det = -det  # the same line with the normal turned round
        ang = line_angle_error_deg(cam, det[None], truth[None])[0]
        assert ang == pytest.approx(_ref_angle(*pts), abs=1e-7)
        assert 0.0 <= ang <= 90.0
        assert hesse_distance_px(cam, det[None])[0] == pytest.approx(_ref_rho(pts[0], pts[1]), rel=1e-9, abs=1e-9)
        want = abs(_ref_rho(pts[0], pts[1]) - _ref_rho(pts[2], pts[3]))
        assert hesse_error_px(cam, det[None], truth[None])[0] == pytest.approx(want, rel=1e-9, abs=1e-9)


def test_hesse_distance_of_simple_lines():
    cam = Camera(200, 100, 90.0, 110.0, 99.5, 49.5)
    # The row v = 30 lies 30 px below the top-left pixel's centre; the column u = 12, 12 px right of it.
    row = _through(cam, (0.0, 30.0), (10.0, 30.0))
    col = _through(cam, (12.0, 0.0), (12.0, 10.0))
    np.testing.assert_allclose(hesse_distance_px(cam, np.stack([row, col])), [30.0, 12.0], atol=1e-9)
    assert line_angle_error_deg(cam, row[None], col[None])[0] == pytest.approx(90.0, abs=1e-9)
    # The diagonal through (0, 0) and (100, 100): 45 deg to the rows, through the origin.
    diag = _through(cam, (0.0, 0.0), (100.0, 100.0))
    assert line_angle_error_deg(cam, diag[None], row[None])[0] == pytest.approx(45.0, abs=1e-9)
    assert hesse_distance_px(cam, diag[None])[0] == pytest.approx(0.0, abs=1e-9)
    assert np.isnan(line_angle_error_deg(cam, np.full((1, 3), np.nan), row[None])[0])


def test_public_pass_thresholds():
    np.testing.assert_array_equal(
        public_pass([4.99, 5.0, 1.0, 1.0, np.nan], [0.01, 0.01, 0.0499, 0.05, 0.0]),
        [True, False, True, False, False],
    )


def test_public_summary_counts_a_miss_as_a_failure():
    scores = pd.DataFrame({
        "valid": [True, True, True, False],
        "angle_err_deg": [1.0, 3.0, 8.0, np.nan],
        "hesse_err_px": [2.0, 4.0, 6.0, np.nan],
        "hesse_err_share": [0.01, 0.02, 0.03, np.nan],
    })  # fmt: skip
    s = public_summary(scores)
    assert s["public_pass_rate"] == pytest.approx(2 / 4)  # the 8 deg frame and the miss fail
    assert s["public_angle_mean_deg"] == pytest.approx(4.0) and s["public_angle_median_deg"] == pytest.approx(3.0)
    assert s["public_hesse_mean_px"] == pytest.approx(4.0) and s["public_hesse_mean_share"] == pytest.approx(0.02)
    assert math.isnan(public_summary(scores.drop(columns="hesse_err_px"))["public_pass_rate"])  # an old table
