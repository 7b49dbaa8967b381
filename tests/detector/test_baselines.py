import numpy as np
import pytest
from horizon_bench.detector.base import FrameInput, make_detector
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import true_horizon
from horizon_bench.scenes.lines import wrap_deg
from horizon_bench.scenes.synthetic import horizon_image

PINHOLE = Camera.from_fov(640, 480, 60.0)
BARREL = Camera.from_fov(640, 480, 60.0, -0.3, 0.1)


@pytest.mark.parametrize("camera", [PINHOLE, BARREL], ids=["pinhole", "barrel"])
@pytest.mark.parametrize("name", ["hough", "ettinger", "undistort-then-search"])
@pytest.mark.parametrize("att", [Attitude(0, 3.0, 10.0), Attitude(0, -4.0, -25.0)])
def test_baselines_find_a_clear_horizon(camera, name, att):
    img = horizon_image(camera, att, seed=2)
    truth = true_horizon(camera, camera_down(att, Mount()))
    frame = FrameInput(Calibration(camera), 0.0, att.pitch_deg + 3.0, att.roll_deg - 3.0)
    det = make_detector(name).run(img, frame)
    assert det.valid, name
    tol = {"hough": 0.3, "ettinger": 1.0, "undistort-then-search": 0.6}[name]
    assert abs(wrap_deg(det.roll_deg - truth.roll_deg)) < tol
    assert abs(det.pitch_deg - truth.pitch_deg) < tol
    assert det.polyline_px, "a valid detection carries its distorted curve"


def test_ahrs_only_returns_the_prior():
    img = horizon_image(BARREL, Attitude(0, 0, 0))
    det = make_detector("ahrs-only").run(img, FrameInput(Calibration(BARREL), 0.0, 4.0, 7.0))
    assert det.valid and det.roll_deg == pytest.approx(7.0) and det.pitch_deg == pytest.approx(4.0)


@pytest.mark.parametrize("name", ["hough", "ettinger"])
@pytest.mark.parametrize("fill", [0, 65535])
def test_vision_only_detectors_refuse_blank_images(name, fill):
    img = np.full((480, 640), fill, np.uint16)
    assert not make_detector(name).run(img, FrameInput(Calibration(BARREL))).valid


@pytest.mark.parametrize("name", ["hough", "ettinger", "gradient-sampling", "robust"])
def test_an_image_of_another_size_is_answered_invalid_naming_both_sizes(name):
    img = np.full((240, 320), 1000, np.uint16)  # BARREL is 640x480
    det = make_detector(name).run(img, FrameInput(Calibration(BARREL), 0.0, 0.0, 0.0))
    assert not det.valid
    assert det.extra["reason"] == f"image 320x240 does not match the camera ({BARREL.width}x{BARREL.height})"
