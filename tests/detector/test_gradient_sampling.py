import math

import numpy as np
import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.detector.base import FrameInput, make_detector, normalize_image
from horizon_bench.detector.gradient_sampling import search_fast, search_grid, search_reference
from horizon_bench.detector.prior import ahrs_prior
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import true_horizon
from horizon_bench.scenes.lines import wrap_deg
from horizon_bench.scenes.synthetic import horizon_image

PINHOLE = Camera.from_fov(1280, 960, 60.0)
STRONG = Camera.from_fov(1280, 960, 60.0, -0.35, 0.12)
ATTITUDES = [Attitude(0, 2.0, 0.0), Attitude(10, 4.0, 14.0), Attitude(-20, -3.0, -22.0)]


@pytest.mark.parametrize("camera", [PINHOLE, STRONG], ids=["no-distortion", "strong-distortion"])
@pytest.mark.parametrize("att", ATTITUDES, ids=["level", "right-bank", "left-bank"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_recovers_the_horizon_from_a_prior_5_deg_off(camera, att, sign):
    img = horizon_image(camera, att, seed=3)
    truth = true_horizon(camera, camera_down(att, Mount()))
    frame = FrameInput(Calibration(camera), att.yaw_deg, att.pitch_deg + 5.0 * sign, att.roll_deg + 5.0 * sign)
    det = make_detector("gradient-sampling").run(img, frame)
    assert det.valid
    assert abs(wrap_deg(det.roll_deg - truth.roll_deg)) <= 0.3
    assert abs(det.pitch_deg - truth.pitch_deg) <= 0.3
    prior = ahrs_prior(frame.calibration, frame.ahrs_yaw_deg, frame.ahrs_pitch_deg, frame.ahrs_roll_deg)
    assert abs(prior.line.pitch_deg - truth.pitch_deg) > 4.0  # the prior really was off


def test_native_distortion_matters_on_a_strong_lens():
    att = Attitude(0, -6.0, 18.0)  # horizon above the centre: strongly bent
    img = horizon_image(STRONG, att, seed=4)
    truth = true_horizon(STRONG, camera_down(att, Mount()))
    frame = FrameInput(Calibration(STRONG), 0.0, att.pitch_deg + 3.0, att.roll_deg + 3.0)
    native = make_detector("gradient-sampling").run(img, frame)
    straight = make_detector("gradient-sampling", {"distortion": False}).run(img, frame)
    err = lambda d: abs(d.pitch_deg - truth.pitch_deg) + abs(wrap_deg(d.roll_deg - truth.roll_deg))  # noqa: E731
    assert err(native) < 0.3 < err(straight)


def test_distortion_free_variant_is_chosen_for_a_pinhole_camera():
    det = make_detector("gradient-sampling")
    assert det.uses_distortion(STRONG) and not det.uses_distortion(PINHOLE)
    assert not make_detector("gradient-sampling", ["distortion=false"]).uses_distortion(STRONG)


@pytest.mark.parametrize("camera", [PINHOLE, STRONG])
@pytest.mark.parametrize("seed", [0, 1])
def test_fast_kernel_and_reference_pick_the_same_candidate(camera, seed):
    gen = np.random.default_rng(seed)
    att = Attitude(0, float(gen.uniform(-5, 5)), float(gen.uniform(-20, 20)))
    raw = horizon_image(camera, att, seed=seed, noise=0.03)
    params = make_detector("gradient-sampling", {"samples": 16, "deg_range": 6, "shift_range_px": 40}).params
    prior = ahrs_prior(Calibration(camera), 0.0, att.pitch_deg + 1.5, att.roll_deg - 2.0)
    grid = search_grid(prior, camera, params)
    for distort in (True, False):
        r_ref, k_ref, s_ref, _ = search_reference(normalize_image(raw), camera, grid, distort, params.min_pairs)
        r, k, s = search_fast(raw, camera, grid, distort, params.min_pairs)
        assert (r, k) == (r_ref, k_ref)
        assert s / 65535.0 == pytest.approx(s_ref, rel=1e-6)


def test_every_search_parameter_is_settable():
    att = Attitude(0, 1.0, 8.0)
    img = horizon_image(STRONG, att, seed=5)
    truth = true_horizon(STRONG, camera_down(att, Mount()))
    frame = FrameInput(Calibration(STRONG), 0.0, att.pitch_deg - 2.0, att.roll_deg + 2.0)
    params = ["samples=40", "deg_range=4", "deg_step=0.5", "shift_range_px=60", "shift_step_px=2", "gap_steps=2"]
    det = make_detector("gradient-sampling", params).run(img, frame)
    assert det.valid and abs(det.pitch_deg - truth.pitch_deg) < 0.15
    assert det.extra["rotation_deg"] % 0.5 == 0.0 and det.extra["shift_px"] % 2.0 == 0.0


def test_bad_parameters_are_refused_with_the_names():
    with pytest.raises(HorizonBenchError, match=r"samples = '1'.*parameters: samples"):
        make_detector("gradient-sampling", ["samples=1"])
    with pytest.raises(HorizonBenchError, match="colour"):
        make_detector("gradient-sampling", ["colour=red"])


@pytest.mark.parametrize("fill", [0, 65535, 30000])
def test_blank_and_saturated_images_are_not_valid(fill):
    img = np.full((960, 1280), fill, np.uint16)
    det = make_detector("gradient-sampling").run(img, FrameInput(Calibration(STRONG), 0.0, 2.0, 3.0))
    assert not det.valid


@pytest.mark.parametrize(
    "ahrs",
    [(0.0, -60.0, 0.0), (0.0, 70.0, 0.0), (math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, math.nan)],
    ids=["nose-down", "nose-up", "nan-yaw", "inf-pitch", "nan-roll"],
)
def test_invalid_or_off_image_priors_are_not_valid(ahrs):
    img = horizon_image(PINHOLE, Attitude(0, 0, 0))
    for name in ("gradient-sampling", "ahrs-only", "undistort-then-search"):
        det = make_detector(name).run(img, FrameInput(Calibration(PINHOLE), *ahrs))
        assert not det.valid, name


def test_horizon_off_the_image_gives_no_detection():
    att = Attitude(0, 45.0, 0)  # nose high: all sky
    img = horizon_image(PINHOLE, att)
    det = make_detector("gradient-sampling").run(img, FrameInput(Calibration(PINHOLE), 0.0, 20.0, 0.0))
    assert not det.valid


def test_wrong_image_size_is_not_valid():
    det = make_detector("gradient-sampling").run(
        np.zeros((10, 10), np.uint8), FrameInput(Calibration(PINHOLE), 0, 0, 0)
    )
    assert not det.valid
