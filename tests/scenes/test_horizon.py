import math

import cv2
import numpy as np
import pytest
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import (
    Earth,
    attitude_from_line,
    below_horizon,
    cone_curve,
    dip_angle,
    flat_horizon_line,
    ground_mask_of_rays,
    sky_fractions,
    sky_mask,
    true_horizon,
    true_horizons,
)
from horizon_bench.scenes.lines import wrap_deg
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

SMALL = Camera.from_fov(320, 240, 60.0)
SMALL_BARREL = Camera.from_fov(320, 240, 60.0, -0.35, 0.12)
SMALL_WIDE = Camera(480, 270, 220.0, 220.0, 239.5, 134.5, -0.22, 0.03)


def test_dip_values():
    # cos(dip) = R / (R + h): about 0.32 deg at 100 m and 1.0 deg at 1000 m.
    r = 6_371_000.0
    for h in (100.0, 1000.0, 3000.0):
        assert dip_angle(h, r) == pytest.approx(math.acos(r / (r + h)), rel=1e-6)
    assert math.degrees(dip_angle(100.0)) == pytest.approx(0.32, abs=0.005)
    assert math.degrees(dip_angle(1000.0)) == pytest.approx(1.01, abs=0.01)
    assert dip_angle(1000.0, refraction=0.13) < dip_angle(1000.0)


def test_spherical_needs_altitude():
    with pytest.raises(InvalidParameterError, match="altitude_m"):
        Earth("spherical").dip_rad(None)
    with pytest.raises(InvalidParameterError, match=r"world\.earth"):
        Earth("round")


@pytest.mark.parametrize("altitude", [100.0, 1000.0])
def test_spherical_level_horizon_sits_at_the_dip(altitude):
    cam = Camera.from_fov(1280, 960, 60.0)
    dip = Earth("spherical").dip_rad(altitude)
    truth = true_horizon(cam, camera_down(Attitude(0, 0, 0), Mount()), dip)
    # Level flight: the horizon curve's centre lies tan(dip) below the principal point.
    piece = truth.polyline_px[0]
    centre = np.interp(cam.cx, piece[:, 0], piece[:, 1])
    assert (centre - cam.cy) / cam.fy == pytest.approx(math.tan(dip), rel=1e-4)
    # Hand derivation: the horizon ray at azimuth phi off the axis is (cos(dip) sin(phi), sin(dip),
    # cos(dip) cos(phi)), so the curve is y = tan(dip) sqrt(1 + x^2). Nearly flat and symmetric, its
    # TLS line is level at the curve's mean height over x in [-a, a], a = tan(30 deg) (the image's
    # half width): d = tan(dip) (a sqrt(1 + a^2) + asinh(a)) / (2 a).
    a = math.tan(math.radians(30.0))
    d = math.tan(dip) * (a * math.sqrt(1 + a * a) + math.asinh(a)) / (2 * a)
    assert truth.line.d == pytest.approx(d, rel=1e-3)
    assert truth.roll_deg == pytest.approx(0.0, abs=1e-9)


def test_cone_at_zero_dip_is_the_polynomial_curve():
    g = camera_down(Attitude(0, 4, 17), Mount())
    flat = true_horizon(SMALL_BARREL, g, spacing_px=0.02)
    _, pieces = cone_curve(SMALL_BARREL, g, 0.0)
    tree = cKDTree(np.concatenate(flat.polyline_px))
    dist, _ = tree.query(np.concatenate(pieces))
    assert dist.max() < 0.05


def _boundary_pixels(mask):
    m = mask > 0
    b = np.zeros_like(m)
    b[:, :-1] |= m[:, :-1] != m[:, 1:]
    b[:, 1:] |= m[:, :-1] != m[:, 1:]
    b[:-1, :] |= m[:-1, :] != m[1:, :]
    b[1:, :] |= m[:-1, :] != m[1:, :]
    v, u = np.nonzero(b)
    return np.stack([u, v], -1).astype(float)


@pytest.mark.parametrize("cam", [SMALL, SMALL_BARREL, SMALL_WIDE], ids=["pinhole", "barrel", "wide"])
@pytest.mark.parametrize("earth_alt", [None, 100.0, 1000.0])
@pytest.mark.parametrize(("pitch", "roll"), [(0.0, 0.0), (6.0, -25.0), (-10.0, 40.0)])
def test_mask_boundary_follows_the_curve(cam, earth_alt, pitch, roll):
    dip = 0.0 if earth_alt is None else Earth("spherical").dip_rad(earth_alt)
    g = camera_down(Attitude(10.0, pitch, roll), Mount())
    truth = true_horizon(cam, g, dip, spacing_px=0.1)
    mask = sky_mask(cam, g, dip)
    assert truth.visible
    boundary = _boundary_pixels(mask)
    assert len(boundary) > cam.width // 2
    dist, _ = cKDTree(np.concatenate(truth.polyline_px)).query(boundary)
    assert dist.max() < 1.0
    # Sky above: the pixel straight up from the curve's middle is sky.
    mid = truth.polyline_px[0][len(truth.polyline_px[0]) // 2]
    assert mask[int(mid[1]) - 3, int(mid[0])] == 255 or mid[1] < 3
    assert mask[min(int(mid[1]) + 3, cam.height - 1), int(mid[0])] == 0 or mid[1] > cam.height - 4


def test_invisible_horizon():
    g = camera_down(Attitude(0, -50.0, 0), Mount())  # nose far down: only ground
    truth = true_horizon(SMALL, g)
    assert not truth.visible and truth.polyline_px == []
    assert truth.line is not None  # the flat line is still defined, just out of view
    assert (sky_mask(SMALL, g) == 0).all()
    up = true_horizon(SMALL, camera_down(Attitude(0, 60.0, 0), Mount()), Earth("spherical").dip_rad(500.0))
    assert not up.visible and up.line is None


def test_straight_down_has_no_line():
    truth = true_horizon(SMALL, np.array([0.0, 0.0, 1.0]))
    assert truth.line is None and not truth.visible


def test_horizon_crossing_the_image_twice_gives_two_pieces():
    # A barrel lens with the horizon just above the top border: the bowed curve comes in from
    # the left, leaves through the top, comes back and leaves on the right.
    cam = Camera(480, 360, 300.0, 300.0, 239.5, 179.5, -0.3, 0.05)
    g = camera_down(Attitude(0, -35.0, 0), Mount())
    truth = true_horizon(cam, g, spacing_px=0.1)
    mask = sky_mask(cam, g)
    assert len(truth.polyline_px) == 2
    boundary = _boundary_pixels(mask)
    dist, _ = cKDTree(np.concatenate(truth.polyline_px)).query(boundary)
    assert dist.max() < 1.0


def test_wrap_deg():
    assert wrap_deg(180.0) == 180.0
    assert wrap_deg(-180.0) == 180.0
    assert wrap_deg(190.0) == pytest.approx(-170.0)
    np.testing.assert_allclose(wrap_deg(np.array([359.0, -359.0, 0.0])), [-1.0, 1.0, 0.0])


@pytest.mark.parametrize("cam", [SMALL, SMALL_BARREL, SMALL_WIDE], ids=["pinhole", "barrel", "wide"])
@pytest.mark.parametrize("earth_alt", [None, 300.0])
def test_sky_mask_matches_a_per_pixel_reference(cam, earth_alt):
    # Reference: every pixel centre undistorted by OpenCV, its ray turned into the world by scipy
    # (R_wb = Rz Ry Rx, forward camera axes written out), ground when it points below the horizontal
    # by more than the dip (the dip from cos(dip) = R / (R + h)).
    att = (15.0, 4.0, -18.0)
    dip = 0.0 if earth_alt is None else math.acos(6_371_000.0 / (6_371_000.0 + earth_alt))
    r_wb = Rotation.from_euler("ZYX", att, degrees=True).as_matrix()
    body_from_camera = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    g = (r_wb @ body_from_camera).T @ [0.0, 0.0, 1.0]
    vv, uu = np.mgrid[0 : cam.height, 0 : cam.width]
    pts = np.stack([uu.ravel(), vv.ravel()], -1).astype(float).reshape(-1, 1, 2)
    # OpenCV never meets an eps of 1e-15 and runs every iteration; by 100 its points stop changing.
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    xy = cv2.undistortPointsIter(pts, cam.matrix, np.array([cam.k1, cam.k2, 0, 0.0]), None, None, criteria)
    x, y = xy.reshape(-1, 2).T
    ground = (g[0] * x + g[1] * y + g[2]) / np.sqrt(x * x + y * y + 1.0) > math.sin(dip)
    expected = np.where(ground, 0, 255).astype(np.uint8)
    got = sky_mask(cam, camera_down(Attitude(*att), Mount()), dip)
    assert got.dtype == np.uint8 and got.shape == (cam.height, cam.width)
    assert 0 < (expected == 255).sum() < expected.size  # the horizon crosses the image
    np.testing.assert_array_equal(got.ravel(), expected)


def test_attitude_from_line_inverts_the_horizon():
    for mount in (Mount(), Mount(yaw_deg=27.5), Mount(yaw_deg=-27.5, pitch_deg=-3.0)):
        att = Attitude(12.0, 4.0, -17.0)
        line = flat_horizon_line(camera_down(att, mount))
        pitch, roll = attitude_from_line(line.nx, line.ny, line.d, mount.body_from_camera())
        assert float(pitch) == pytest.approx(4.0, abs=1e-9) and float(roll) == pytest.approx(-17.0, abs=1e-9)


@pytest.mark.parametrize("dip", [0.0, math.radians(0.8)])
def test_the_angle_below_the_horizon_is_positive_exactly_on_the_ground(dip):
    cam = SMALL_BARREL
    g = camera_down(Attitude(0.0, 3.0, 21.0), Mount())
    below = below_horizon(cam, g, dip)
    ground = ground_mask_of_rays(cam.pixel_rays(), g, dip)
    assert ground.any() and (~ground).any()
    np.testing.assert_array_equal(below > 0, ground)
    # The angle itself: a ray's elevation below the horizontal, less the dip.
    rays = cam.pixel_rays()
    want = np.degrees(np.arcsin(rays @ g) - dip)
    np.testing.assert_allclose(np.degrees(below), want, atol=1e-9)


# Frames of one batch: level, banked and pitched, looking up (no horizon), straight down (all ground).
BATCH_ATTITUDES = [(0.0, 0.0, 0.0), (10.0, 4.0, -28.0), (0.0, -9.0, 50.0), (0.0, 70.0, 0.0), (0.0, -90.0, 0.0)]


def test_sky_fractions_count_the_ground_test_pixel_by_pixel():
    # A size that the counting blocks do not divide, strong distortion, flat and spherical frames.
    cam = Camera.from_fov(101, 75, 70.0, -0.3, 0.1)
    g = np.array([camera_down(Attitude(*a), Mount()) for a in BATCH_ATTITUDES] * 2)
    dips = np.repeat([0.0, Earth("spherical").dip_rad(900.0)], len(BATCH_ATTITUDES))
    expected = [1.0 - ground_mask_of_rays(cam.pixel_rays(), gk, dk).mean() for gk, dk in zip(g, dips, strict=True)]
    got = sky_fractions(cam, g, dips)
    assert got.tolist() == expected  # the same pixels, exactly
    assert 0.0 in got and 1.0 in got and ((got > 0.0) & (got < 1.0)).sum() >= 6


def test_a_batch_of_horizons_is_each_frame_alone():
    g = np.array([camera_down(Attitude(*a), Mount()) for a in BATCH_ATTITUDES] * 2)
    dips = np.repeat([0.0, Earth("spherical").dip_rad(900.0)], len(BATCH_ATTITUDES))
    batch = true_horizons(SMALL_BARREL, g, dips)
    assert [t.visible for t in batch] == [True, True, True, False, False] * 2
    for got, gk, dk in zip(batch, g, dips, strict=True):
        alone = true_horizon(SMALL_BARREL, gk, dk)
        assert got.visible == alone.visible and got.dip_rad == alone.dip_rad
        assert (got.line is None) == (alone.line is None)
        if got.line is not None:
            line = (alone.line.nx, alone.line.ny, alone.line.d)
            assert (got.line.nx, got.line.ny, got.line.d) == pytest.approx(line, abs=1e-12)
        assert len(got.polyline_px) == len(alone.polyline_px)
        for a, b in zip(got.polyline_px, alone.polyline_px, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
    with pytest.raises(InvalidParameterError, match="dips_rad"):
        true_horizons(SMALL, g, dips[:3])
