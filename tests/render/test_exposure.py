import numpy as np
import pytest
from horizon_bench.render.exposure import auto_ev, metered
from horizon_bench.render.sensor import expose
from horizon_bench.scenes.camera import Camera

from tests.conftest import clean_sensor

CAM = Camera.from_fov(160, 120, 60.0)


def test_auto_exposure_brings_the_metered_scene_to_mid_grey():
    rad = np.full((120, 160), 37.0)  # any units: the meter sets the EV
    s = clean_sensor(exposure="auto", bit_depth=16, full_well_e=1e5, read_noise_e=0.0, vignetting=0.0)
    img = expose(rad, CAM, s, 0, 0, "c")
    assert img.mean() / 65535.0 == pytest.approx(0.18, rel=0.005)


def test_centre_weighted_metering_weighs_the_centre():
    v, u = np.mgrid[0:120, 0:160]
    rho2 = ((u - 79.5) ** 2 + (v - 59.5) ** 2) / 100.0**2  # half-diagonal of 160 x 120 is 100 px
    w = np.exp(-rho2 / (2 * 0.4**2))
    scene = np.where(v < 60, 1.0, 0.1)  # bright sky over dark ground
    s = clean_sensor(exposure="auto")
    assert metered(scene, s) == pytest.approx((w * scene).sum() / w.sum())
    assert auto_ev(scene, s) == pytest.approx(np.log2(0.18 / ((w * scene).sum() / w.sum())), abs=0.5 / 1024)
    assert auto_ev(scene, s) * 1024 == round(auto_ev(scene, s) * 1024)  # in steps of 1/1024 EV
    centre_bright = np.where((abs(u - 80) < 30) & (abs(v - 60) < 20), 1.0, 0.1)
    assert metered(centre_bright, s) > centre_bright.mean()


def test_percentile_metering_and_the_limits():
    scene = np.linspace(0.0, 2.0, 120 * 160).reshape(120, 160)
    s = clean_sensor(exposure="auto", metering="percentile", meter_percentile=99.0, meter_target=0.9)
    assert auto_ev(scene, s) == pytest.approx(np.log2(0.9 / np.percentile(scene, 99.0)), abs=0.5 / 1024)
    limited = clean_sensor(exposure="auto", auto_min_ev=-1.0, auto_max_ev=2.0)
    assert auto_ev(np.full((4, 4), 1e-6), limited) == 2.0
    assert auto_ev(np.full((4, 4), 1e6), limited) == -1.0
    assert auto_ev(np.zeros((4, 4)), limited) == 2.0  # a black frame: the longest exposure
