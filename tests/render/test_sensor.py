import numpy as np
import pytest
from horizon_bench.render.sensor import expose, vignetting
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SensorSpec

CAM = Camera.from_fov(64, 48, 60.0)


def test_noise_is_seeded_per_frame_and_camera():
    rad = np.full((48, 64, 3), 4.0)
    s = SensorSpec()
    a = expose(rad, CAM, s, seed=1, frame=3, camera_name="cam0")
    assert np.array_equal(a, expose(rad, CAM, s, seed=1, frame=3, camera_name="cam0"))
    assert not np.array_equal(a, expose(rad, CAM, s, seed=1, frame=4, camera_name="cam0"))
    assert not np.array_equal(a, expose(rad, CAM, s, seed=1, frame=3, camera_name="cam1"))


def test_exposure_bit_depth_and_shot_noise():
    s = SensorSpec(bit_depth=12, exposure_ev=-4.0, full_well_e=10_000.0, read_noise_e=0.0, vignetting=0.0)
    lum = np.full((200, 200), 0.5 * 16.0)  # half of full well after -4 EV
    img = expose(lum, Camera.from_fov(200, 200, 60.0), s, seed=0, frame=0, camera_name="c")
    assert np.all(img % 16 == 0)  # 12 bits, MSB-aligned in 16
    dn = img.astype(float) / 16.0
    assert dn.mean() == pytest.approx(0.5 * 4095, rel=0.01)
    # Poisson: variance in electrons equals the mean (5000 e-).
    electrons = dn / 4095 * 10_000.0
    assert electrons.var() == pytest.approx(5000.0, rel=0.1)


def test_read_noise_and_vignetting():
    s = SensorSpec(bit_depth=16, exposure_ev=0.0, full_well_e=1000.0, read_noise_e=20.0, vignetting=0.0)
    img = expose(np.full((100, 100), 0.3), Camera.from_fov(100, 100, 60.0), s, seed=2, frame=0, camera_name="c")
    electrons = img.astype(float) / 65535.0 * 1000.0
    assert electrons.std() == pytest.approx(np.sqrt(300.0 + 20.0**2), rel=0.1)
    v = vignetting(Camera.from_fov(101, 101, 90.0), 1.0)
    assert v[50, 50] == pytest.approx(1.0) and v[0, 0] < v[50, 0] < 1.0
