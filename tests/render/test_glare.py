import math

import numpy as np
import pytest
from horizon_bench.render.glare import SUN_SOLID_ANGLE_SR, psf, sun_glare, sun_in_camera
from horizon_bench.render.sensor import expose
from horizon_bench.scenes.attitude import Mount, world_from_body
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SkySpec

from tests.conftest import clean_sensor

CAM = Camera.from_fov(160, 120, 60.0)
GLARE = {"bloom": 0.05, "glare": 0.02, "bloom_px": 2.0, "glare_px": 4.0, "glare_power": 3.0}


def _sun(elevation_deg, azimuth_deg, yaw_deg):
    r_wb = world_from_body(math.radians(yaw_deg), 0.0, 0.0)
    return sun_in_camera(SkySpec(sun_elevation_deg=elevation_deg, sun_azimuth_deg=azimuth_deg), r_wb,
                         Mount().body_from_camera())  # fmt: skip


def test_the_psf_conserves_energy():
    s = clean_sensor(**GLARE)
    r = np.hypot(*np.mgrid[-600:601, -600:601].astype(float))
    inside = psf(r[r <= 600.0], s).sum()
    # The halo's energy beyond R, from its closed form: (1 + (p - 1) R / r0) (1 + R / r0)^(1 - p).
    tail = 0.02 * (1 + 2 * 600 / 4.0) * (1 + 600 / 4.0) ** -2.0
    assert inside + tail == pytest.approx(0.05 + 0.02, rel=1e-3)


def test_the_sun_straight_ahead_lies_on_the_centre_column_at_its_elevation():
    sun = _sun(10.0, 120.0, yaw_deg=120.0)
    u, v = CAM.project(sun)
    assert u == pytest.approx(CAM.cx) and v == pytest.approx(CAM.cy - CAM.fy * math.tan(math.radians(10.0)))
    spread = sun_glare(np.full((120, 160), 2.0), None, CAM, clean_sensor(**GLARE), sun)
    peak = np.unravel_index(np.argmax(spread), spread.shape)
    assert peak == (round(float(v)), round(float(u)))
    # At the peak: the sun's energy (sun_to_sky x the frame's level x its solid angle in pixels) x the PSF at r ~ 0.
    energy = 1.5e5 * 2.0 * SUN_SOLID_ANGLE_SR * CAM.fx * CAM.fy
    r = np.hypot(peak[1] - u, peak[0] - v)
    assert spread[peak] == pytest.approx(energy * psf(np.array(r), clean_sensor(**GLARE)), rel=0.05)
    assert _sun(-2.0, 120.0, 120.0) is None  # below the horizon: no sun


def test_glare_is_absent_when_the_sun_is_far_out_of_view_and_brightens_the_frame_near_it():
    rad = np.full((120, 160, 3), 0.02)
    sky = np.zeros((120, 160), bool)
    sky[:60] = True
    plain = clean_sensor(exposure_ev=2.0)
    behind = expose(rad, CAM, clean_sensor(exposure_ev=2.0, **GLARE), 3, 1, "c", _sun(10.0, 300.0, 120.0), sky)
    assert np.array_equal(behind, expose(rad, CAM, plain, 3, 1, "c"))  # and the same as today's sensor
    near = expose(rad, CAM, clean_sensor(exposure_ev=2.0, **GLARE), 3, 1, "c", _sun(10.0, 160.0, 120.0), sky)
    gain = near.astype(float) - behind
    assert gain[:, -20:].mean() > gain[:, :20].mean() > 0  # the sun is 40 deg right: more glare on the right
