"""The visible skyline of a sky mask: its line against the exact truth, its heights against ridges built by hand."""

import math

import numpy as np
import pytest
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import dip_angle, sky_mask, true_horizon
from horizon_bench.scenes.skyline import measure_skyline, sky_ground_pairs

CAM = Camera(160, 120, 150.0, 150.0, 79.5, 59.5)


@pytest.mark.parametrize(
    ("k1", "altitude", "roll", "pitch"),
    [(0.0, None, 0.0, 1.0), (0.0, None, 12.0, -3.0), (-0.2, None, 7.0, 4.0), (-0.1, 300.0, -20.0, 2.0)],
)
def test_skyline_of_the_true_mask_is_the_true_horizon(k1, altitude, roll, pitch):
    cam = Camera(160, 120, 150.0, 150.0, 79.5, 59.5, k1, 0.0)
    g = camera_down(Attitude(0.0, pitch, roll), Mount())
    dip = 0.0 if altitude is None else dip_angle(altitude)
    sky = measure_skyline(cam, sky_mask(cam, g, dip), g, dip)
    truth = true_horizon(cam, g, dip).line
    assert sky.line.roll_deg == pytest.approx(truth.roll_deg, abs=0.05)
    # Within half a pixel at the principal point: a level line's mask cannot say where in its row.
    assert (sky.line.d - truth.d) * cam.fx == pytest.approx(0.0, abs=0.5)
    assert sky.line.nx * truth.nx + sky.line.ny * truth.ny > 0.999  # both normals towards the ground
    # Pixel-centre classes put the skyline within half a pixel of the curve, on either side.
    assert -0.5 - 1e-6 <= sky.above_px <= 0.5 + 1e-6 and 0.0 <= sky.below_px <= 0.5 + 1e-6
    assert abs(sky.median_px) <= 0.5


def _level_mask(v_horizon: float) -> tuple[np.ndarray, np.ndarray]:
    """A level flat-earth horizon crossing the rows at ``v_horizon`` (pixel-centre coordinates)."""
    pitch = math.degrees(math.atan((v_horizon - CAM.cy) / CAM.fy))  # nose up moves the horizon down
    g = camera_down(Attitude(0.0, pitch, 0.0), Mount())
    rows = np.arange(CAM.height)[:, None] * np.ones((1, CAM.width))
    assert np.array_equal(rows < v_horizon, sky_mask(CAM, g) == 255)  # the test's geometry is the module's
    return rows, g


def test_a_ridge_stands_its_height_above_the_horizon():
    rows, g = _level_mask(60.3)
    sky = rows < 60.3
    sky[:, 40:71] &= rows[:, 40:71] < 60.3 - 7.0  # ground from row 54 up in columns 40..70
    got = measure_skyline(CAM, sky, g)
    # The ridge's top: halfway between the sky row 53 and the ground row 54, 60.3 - 53.5 px up;
    # elsewhere the skyline lies between rows 60 and 61, 0.2 px below the horizon.
    assert got.above_px == pytest.approx(60.3 - 53.5, abs=0.01)
    assert got.below_px == pytest.approx(0.2, abs=0.01) and got.median_px == pytest.approx(-0.2, abs=0.01)
    # A dip where sky shows below the horizon: its depth, positive, in below_px.
    dip = rows < 60.3
    dip[:, 10:20] = rows[:, 10:20] < 64.0
    assert measure_skyline(CAM, dip, g).below_px == pytest.approx(63.5 - 60.3, abs=0.01)


def test_pixels_of_neither_side_are_no_skyline():
    rows, _ = _level_mask(60.3)
    mask = np.where(rows < 60.3, 255, 0).astype(np.uint8)
    mask[50:70, 30:40] = 128  # another aircraft: neither sky nor ground
    s, g = sky_ground_pairs(mask)
    assert len(s) == CAM.width - 10 and np.all(s[:, 1] == 60) and np.all(g[:, 1] == 61)
    assert np.all((s[:, 0] < 30) | (s[:, 0] >= 40))
