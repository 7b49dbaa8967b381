import math

import numpy as np
import pytest

from detector.prior import ahrs_prior, from_pixels, to_pixels, visible_endpoints
from scenes.attitude import Attitude, Mount, camera_down
from scenes.calibration import Calibration
from scenes.camera import Camera
from scenes.horizon import flat_horizon_line, true_horizon
from scenes.lines import HorizonLine

CAM = Camera(1280, 960, 1100.0, 1080.0, 650.0, 470.0, -0.3, 0.1)


def test_prior_from_true_attitude_is_the_true_horizon():
    cal = Calibration(CAM, Mount(yaw_deg=27.5))
    att = Attitude(40.0, 3.0, -12.0)
    prior = ahrs_prior(cal, att.yaw_deg, att.pitch_deg, att.roll_deg)
    truth = true_horizon(CAM, camera_down(att, cal.mount))
    assert prior.valid
    assert prior.line.roll_deg == pytest.approx(truth.roll_deg, abs=1e-9)
    assert prior.line.pitch_deg == pytest.approx(truth.pitch_deg, abs=1e-9)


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
