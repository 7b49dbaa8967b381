import math

import cv2
import numpy as np
import pytest
from horizon_bench.detector.prior import ahrs_prior, from_pixels, to_pixels, visible_endpoints
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line
from horizon_bench.scenes.lines import HorizonLine
from scipy.spatial.transform import Rotation

CAM = Camera(1280, 960, 1100.0, 1080.0, 650.0, 470.0, -0.3, 0.1)


# Columns: camera x, y, z (OpenCV) in body axes (x forward, y right wing, z down), written out by hand.
BODY_FROM_CAMERA = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _world_to_camera(att: Attitude, mount: Mount) -> np.ndarray:
    """``R_cw`` from scipy: ``R_wb = Rz(yaw) Ry(pitch) Rx(roll)``, ``R_bc = R(mount) R_bc0``."""
    r_wb = Rotation.from_euler("ZYX", [att.yaw_deg, att.pitch_deg, att.roll_deg], degrees=True).as_matrix()
    r_bm = Rotation.from_euler("ZYX", [mount.yaw_deg, mount.pitch_deg, mount.roll_deg], degrees=True).as_matrix()
    return (r_wb @ r_bm @ BODY_FROM_CAMERA).T


def _project_directions(r_cw: np.ndarray, directions_w: np.ndarray) -> np.ndarray:
    """Ideal (distortion-free) pixels of world directions, by cv2.projectPoints of far points."""
    in_front = (directions_w @ r_cw.T)[:, 2] > 0.05
    rvec, _ = cv2.Rodrigues(r_cw)
    pts, _ = cv2.projectPoints(1e3 * directions_w[in_front], rvec, np.zeros(3), CAM.matrix, np.zeros(4))
    return pts.reshape(-1, 2)


@pytest.mark.parametrize(
    ("att", "mount"),
    [
        (Attitude(40.0, 3.0, -12.0), Mount(yaw_deg=27.5)),
        (Attitude(-100.0, -7.0, 25.0), Mount(yaw_deg=-27.5, pitch_deg=-4.0, roll_deg=1.5)),
        (Attitude(0.0, 0.0, 0.0), Mount()),
    ],
)
def test_prior_from_true_attitude_is_the_projected_flat_horizon(att, mount):
    # The flat-earth horizon is the image of the horizontal world directions: project them with
    # OpenCV (attitude and mount through scipy) and check that the prior's line holds them,
    # with the ground (directions below the horizontal) on the side its normal points to.
    prior = ahrs_prior(Calibration(CAM, mount), att.yaw_deg, att.pitch_deg, att.roll_deg)
    assert prior.valid
    r_cw = _world_to_camera(att, mount)
    az = np.radians(np.arange(0.0, 360.0, 2.0))

    def directions(elevation_deg: float) -> np.ndarray:
        e = math.radians(elevation_deg)
        return np.stack([np.cos(az) * math.cos(e), np.sin(az) * math.cos(e), np.full_like(az, -math.sin(e))], -1)

    line = prior.pixel_line
    on = _project_directions(r_cw, directions(0.0))
    assert len(on) > 20
    np.testing.assert_allclose((on - line.point) @ line.normal, 0.0, atol=1e-6)  # pixels
    below = _project_directions(r_cw, directions(-3.0))  # NED: world z down, so -3 deg elevation looks down
    above = _project_directions(r_cw, directions(3.0))
    assert np.all((below - line.point) @ line.normal > 0) and np.all((above - line.point) @ line.normal < 0)
    # Roll and pitch from the definition: the normal (to the ground) in normalized coordinates.
    n = np.array([line.normal[0] * CAM.fx, line.normal[1] * CAM.fy])
    n /= np.linalg.norm(n)
    d = n @ ((line.point - [CAM.cx, CAM.cy]) / [CAM.fx, CAM.fy])
    assert prior.line.roll_deg == pytest.approx(math.degrees(math.atan2(n[0], n[1])), abs=1e-9)
    assert prior.line.pitch_deg == pytest.approx(math.degrees(math.atan(d)), abs=1e-9)


def test_level_forward_camera_prior_has_the_aircraft_roll_and_pitch():
    # Hand derivation: a forward camera on a level-yawed aircraft with only pitch (or only roll)
    # sees a line of pitch (or roll) equal to the aircraft's.
    for pitch, roll in ((6.0, 0.0), (-4.0, 0.0), (0.0, 15.0), (0.0, -30.0)):
        prior = ahrs_prior(Calibration(CAM), 0.0, pitch, roll)
        assert prior.line.pitch_deg == pytest.approx(pitch, abs=1e-9)
        assert prior.line.roll_deg == pytest.approx(roll, abs=1e-9)


@pytest.mark.parametrize(("roll", "d"), [(0.0, 0.0), (20.0, 0.3), (-35.0, -0.4), (80.0, 0.1)])
def test_pixel_line_round_trip(roll, d):
    line = HorizonLine.from_roll_pitch(math.radians(roll), math.atan(d))
    px = to_pixels(CAM, line)
    back = from_pixels(CAM, px)
    assert (back.nx, back.ny, back.d) == pytest.approx((line.nx, line.ny, line.d), abs=1e-12)
    # A point on the ideal-pixel line is on the normalized line.
    p = px.point + 123.0 * px.direction
    assert line.signed_distance((p[0] - CAM.cx) / CAM.fx, (p[1] - CAM.cy) / CAM.fy) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(("roll", "d"), [(0.0, 0.0), (20.0, 0.3), (-35.0, -0.4), (60.0, 0.2)])
def test_sampled_endpoints_are_close_to_the_exact_ones(roll, d):
    line = HorizonLine.from_roll_pitch(math.radians(roll), math.atan(d))
    fast = visible_endpoints(CAM, line)
    exact = visible_endpoints(CAM, line, exact=True)
    assert np.abs(fast - exact).max() < 6.0  # pixels: the sampling is a few pixels apart


def test_prior_off_the_image_is_not_valid():
    g = camera_down(Attitude(0, -70.0, 0), Mount())
    line = flat_horizon_line(g)
    assert visible_endpoints(CAM, line) is None
    assert not ahrs_prior(Calibration(CAM), 0.0, -70.0, 0.0).valid
    assert not ahrs_prior(Calibration(CAM), 0.0, 0.0, math.nan).valid
