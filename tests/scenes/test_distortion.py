import math

import cv2
import numpy as np
import pytest
from horizon_bench.core.errors import DistortionFoldError, InvalidParameterError
from horizon_bench.scenes import distortion
from horizon_bench.scenes.camera import Camera
from hypothesis import assume, given, settings
from hypothesis import strategies as st

LENSES = [
    (0.0, 0.0),
    (-0.08, 0.02),  # mild barrel
    (-0.35, 0.12),  # strong barrel
    (0.2, 0.05),  # pincushion
    (0.1, -0.05),
]


def _camera(k1, k2, w=1280, h=960):
    return Camera(w, h, 1100.0, 1090.0, 652.3, 470.1, k1, k2)


@pytest.mark.parametrize(("k1", "k2"), LENSES)
def test_project_matches_opencv(k1, k2):
    cam = _camera(k1, k2)
    rng = np.random.default_rng(1)
    # Points whose images fall across the whole frame.
    u = rng.uniform(-0.5, cam.width - 0.5, 2000)
    v = rng.uniform(-0.5, cam.height - 0.5, 2000)
    rays = cam.unproject(u, v) * rng.uniform(1.0, 500.0, (2000, 1))
    ours = np.stack(cam.project(rays), -1)
    dist = np.array([k1, k2, 0.0, 0.0])
    ref, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.matrix, dist)
    np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6)
    np.testing.assert_allclose(ours, np.stack([u, v], -1), atol=1e-6)


@pytest.mark.parametrize(("k1", "k2"), LENSES)
def test_undistort_matches_opencv(k1, k2):
    cam = _camera(k1, k2)
    rng = np.random.default_rng(2)
    uv = np.stack([rng.uniform(-0.5, cam.width - 0.5, 3000), rng.uniform(-0.5, cam.height - 0.5, 3000)], -1)
    dist = np.array([k1, k2, 0.0, 0.0])
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    ref = cv2.undistortPointsIter(uv.reshape(-1, 1, 2), cam.matrix, dist, None, None, criteria).reshape(-1, 2)
    x, y = cam.pixel_to_undistorted(uv[:, 0], uv[:, 1])
    ours = np.stack([x, y], -1)
    # OpenCV's fixed-point iteration, given enough steps, converges on every point of these
    # lenses (its result re-distorts onto the input, by OpenCV's own projectPoints), and the two
    # inverses agree to 1e-6 px everywhere.
    redist, _ = cv2.projectPoints(np.concatenate([ref, np.ones((len(ref), 1))], -1), np.zeros(3), np.zeros(3),
                                  cam.matrix, dist)  # fmt: skip
    assert np.abs(redist.reshape(-1, 2) - uv).max() < 1e-7
    diff_px = np.abs(ours - ref) * [cam.fx, cam.fy]
    assert diff_px.max() < 1e-6
    # Ours converges everywhere.
    back = np.stack(cam.undistorted_to_pixel(x, y), -1)
    assert np.abs(back - uv).max() < 1e-9


def test_newton_inverse_is_converged_to_1e12():
    k1, k2 = -0.35, 0.12
    r = np.linspace(0.0, 0.9, 10001)
    rd = distortion.distorted_radius(r, k1, k2)
    np.testing.assert_allclose(distortion.undistort_radius(rd, k1, k2), r, atol=1e-12, rtol=0)


def test_radius_beyond_fold_is_nan():
    k1, k2 = -0.5, 0.0
    reach = distortion.max_distorted_radius(k1, k2)
    out = distortion.undistort_radius(np.array([0.5 * reach, 1.01 * reach]), k1, k2)
    assert np.isfinite(out[0]) and np.isnan(out[1])


def test_fold_radius_is_where_slope_vanishes():
    for k1, k2 in [(-0.5, 0.0), (-0.4, 0.02), (0.1, -0.05), (-0.2, -0.1)]:
        rf = distortion.fold_radius(k1, k2)
        assert distortion.radial_slope(rf, k1, k2) == pytest.approx(0.0, abs=1e-12)
        assert np.all(distortion.radial_slope(np.linspace(0, rf, 1000)[:-1], k1, k2) > 0)
    assert math.isinf(distortion.fold_radius(-0.35, 0.12))
    assert math.isinf(distortion.fold_radius(0.2, 0.05))


def test_folding_lens_is_refused_with_its_radius():
    with pytest.raises(DistortionFoldError) as err:
        _camera(-0.6, 0.0)
    msg = str(err.value)
    assert "k1, k2" in msg and "-0.6" in msg and "folds at undistorted radius" in msg
    assert isinstance(err.value, InvalidParameterError)


@settings(max_examples=300, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-0.5, 0.5))
def test_folding_distortion_is_always_refused(k1, k2):
    corner = _camera(0.0, 0.0).corner_radius()
    try:
        cam = _camera(k1, k2)
    except DistortionFoldError:
        # Refused: then the map really is not one-to-one up to the corner plus the margin.
        r = np.linspace(0.0, 3.0, 30001)
        d = distortion.distorted_radius(r, k1, k2)
        monotone = np.concatenate([[True], np.diff(d) > 0]).cumprod().astype(bool)
        assert d[monotone].max() < (1 + distortion.FOLD_MARGIN) * corner + 1e-9
        return
    # Accepted: D is increasing over every radius the image holds.
    r_u = cam.undistorted_corner_radius()
    r = np.linspace(0.0, r_u, 5001)
    assert np.all(distortion.radial_slope(r, k1, k2) > 0)
    assert distortion.distorted_radius(r_u, k1, k2) == pytest.approx(corner, rel=1e-9)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-0.4, 0.4),
    st.floats(-0.1, 0.2),
    st.floats(-0.5, 1279.5),
    st.floats(-0.5, 959.5),
)
def test_pixel_round_trip(k1, k2, u, v):
    try:
        cam = _camera(k1, k2)
    except DistortionFoldError:
        assume(False)
    x, y = cam.pixel_to_undistorted(u, v)
    u2, v2 = cam.undistorted_to_pixel(x, y)
    assert abs(u2 - u) < 1e-8 and abs(v2 - v) < 1e-8


# -- the most distorted lenses the project accepts ----------------------------------------------
# The rule (scenes.distortion.check_invertible, applied by Camera): D(r) = r (1 + k1 r^2 + k2 r^4)
# must stay one-to-one up to (1 + FOLD_MARGIN) times the image's corner radius. Each lens below
# sits at that limit: found by bisection on what Camera accepts, and refused one step further.
W, H, FX, FY, CX, CY = 1280, 960, 1100.0, 1090.0, 652.3, 470.1
CONVERGED = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10000, 1e-16)


def _accepted(k1: float, k2: float) -> bool:
    try:
        Camera(W, H, FX, FY, CX, CY, k1, k2)
    except DistortionFoldError:
        return False
    return True


def _limit(lens, refused: float, accepted: float) -> float:
    """The accepted value next to the refused side, to double precision."""
    for _ in range(200):
        mid = 0.5 * (refused + accepted)
        if mid in (refused, accepted):
            break
        if _accepted(*lens(mid)):
            accepted = mid
        else:
            refused = mid
    return accepted


LIMIT_LENSES = {
    # barrel, k2 = 0: the map folds where k1 r^2 = -1/3, D there is 2/3 of that radius, so by hand
    # the limit is k1 = -1 / (3 (1.5 (1 + margin) corner)^2).
    "barrel-k1": (lambda k: (k, 0.0), -2.0, 0.0),
    # pincushion k1 > 0 turned back by a negative k2.
    "pincushion-k2": (lambda k: (0.2, k), -2.0, 0.0),
    # barrel with a positive k2: the limit is where a (double) fold first appears.
    "barrel-k2": (lambda k: (k, 0.08), -2.0, 0.0),
}


@pytest.mark.parametrize("name", LIMIT_LENSES)
def test_inverse_at_the_corner_of_the_most_distorted_accepted_lens(name):
    lens, refused, accepted = LIMIT_LENSES[name]
    value = _limit(lens, refused, accepted)
    k1, k2 = lens(value)
    assert not _accepted(*lens(value * (1 + 1e-9)))  # one step more distortion is refused
    cam = Camera(W, H, FX, FY, CX, CY, k1, k2)
    corner = cam.corner_radius()
    if name == "barrel-k1":
        assert k1 == pytest.approx(-1.0 / (3.0 * (1.5 * (1 + distortion.FOLD_MARGIN) * corner) ** 2), rel=1e-12)
    ul, ur, vt, vb = cam.bounds
    corners = np.array([[ul, vt], [ur, vt], [ul, vb], [ur, vb]])
    x, y = cam.pixel_to_undistorted(corners[:, 0], corners[:, 1])
    # Round trip through the project's own distortion, and by OpenCV's projectPoints.
    np.testing.assert_allclose(np.stack(cam.undistorted_to_pixel(x, y), -1), corners, atol=1e-9, rtol=0)
    dist = np.array([k1, k2, 0.0, 0.0])
    pts = np.stack([x, y, np.ones_like(x)], -1)
    projected, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.matrix, dist)
    np.testing.assert_allclose(projected.reshape(-1, 2), corners, atol=1e-9, rtol=0)
    # OpenCV's inverse, iterated to convergence (cv2.undistortPoints' default of 5 steps is not
    # enough this close to the fold), gives the same undistorted corners.
    ref = cv2.undistortPointsIter(corners.reshape(-1, 1, 2), cam.matrix, dist, None, None, CONVERGED).reshape(-1, 2)
    np.testing.assert_allclose(np.stack([x, y], -1) * [FX, FY], ref * [FX, FY], atol=1e-9, rtol=0)
