"""The picture check whichever side is brighter (snow under a hazy sky: the ground), and a horizon
hidden by the sun's glare counted apart (synthetic 160x120 images, no renderer)."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from horizon_bench.render import visibility
from horizon_bench.render.glare import glare_to_sky, sun_glare, sun_in_camera
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down, world_from_body
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.sequence import Sequence
from horizon_bench.scenes.spec import SensorSpec, SkySpec

CAM = Camera(160, 120, 150.0, 150.0, 79.5, 59.5)
V_HORIZON = 60.3
PITCH_DEG = math.degrees(math.atan((V_HORIZON - CAM.cy) / CAM.fy))
G = camera_down(Attitude(0.0, PITCH_DEG, 0.0), Mount())
ROWS = np.arange(CAM.height, dtype=float)[:, None] * np.ones((1, CAM.width))
SKY = ROWS < V_HORIZON
GLARE = SensorSpec(bloom=0.1, bloom_px=6.0, glare=0.3, glare_px=8.0, glare_power=3.0)
BLINDING = SensorSpec(bloom=0.1, bloom_px=6.0, glare=0.5, glare_px=20.0, glare_power=3.0)  # a wide, strong halo


def _image(sky_level: float, ground_level: float, seed: int = 0) -> np.ndarray:
    noise = np.random.default_rng(seed).normal(0.0, 0.004, ROWS.shape)
    return (np.where(SKY, sky_level, ground_level) + noise).astype(np.float32)


def _summary(rows: list[dict]) -> dict:
    # A spherical earth seen from 300 m through clear air: every frame must show its edge.
    meta = {"world": {"earth": "spherical"}, "spec": {"sky": {"haze_visibility_km": 1000.0}}}
    frames = pd.DataFrame([{"frame": i, "camera": "cam0", "visible": True, "altitude_m": 300.0, **r}
                           for i, r in enumerate(rows)])  # fmt: skip
    return visibility.summary(Sequence(Path("synthetic"), meta, frames), frames)


def test_a_ground_brighter_than_the_sky_is_its_mirror_image():
    """The check of 1 - image (the ground now the brighter side) is the check of the image with the
    contrast and the step negated: the same offset, the same noise, seen alike."""
    image = _image(0.7, 0.35)
    sky_up, ground_up = visibility.measure(image, CAM, G), visibility.measure(1.0 - image, CAM, G)
    assert sky_up.horizon_seen and ground_up.horizon_seen
    assert sky_up.horizon_contrast == pytest.approx(0.35, abs=0.01)
    assert ground_up.horizon_contrast == pytest.approx(-sky_up.horizon_contrast, abs=1e-5)
    assert ground_up.horizon_step == pytest.approx(-sky_up.horizon_step, abs=1e-5)
    assert ground_up.edge_offset_px == pytest.approx(sky_up.edge_offset_px, abs=1e-3)
    assert sky_up.edge_offset_px == pytest.approx(0.0, abs=0.3)
    assert ground_up.horizon_noise == pytest.approx(sky_up.horizon_noise, rel=1e-3)
    assert _summary([ground_up.to_row()])["failures"] == []


def test_the_step_sought_is_of_the_contrasts_sign():
    """Bright snow under a duller sky, with a dark wood 8 px below the horizon: its fall is the
    larger step, but of the other sign; the finder keeps to the rise at the label."""
    image = _image(0.4, 0.6)
    image[ROWS >= V_HORIZON + 8.0] = 0.1
    seen = visibility.measure(image, CAM, G)
    assert seen.horizon_contrast == pytest.approx(-0.2, abs=0.01)
    assert seen.edge_offset_px == pytest.approx(0.0, abs=0.3) and seen.horizon_seen
    # Half a pixel either side of v = 60.3: rows 59-60 (sky) against 0.2 of row 60 and 0.8 of row 61.
    assert seen.horizon_step == pytest.approx(-0.2 * 0.8, abs=0.01)
    # A rise that lies away from the label is not the horizon: the same snow from row 64 on (3.2 px below).
    late = np.where(ROWS < V_HORIZON + 3.0, 0.4, 0.6).astype(np.float32)
    off = visibility.measure(late, CAM, G)
    assert off.horizon_contrast < 0 and not off.horizon_seen and off.edge_offset_px == pytest.approx(3.2, abs=0.3)
    assert len(_summary([off.to_row()])["failures"]) == 1


def test_the_glare_on_the_horizon_is_what_sun_glare_adds_there():
    """``horizon_glare`` is the mean, over the horizon's points, of the light ``render.glare.sun_glare``
    adds to a frame whose sky is 1 (so in units of the sky), 0 with the sun behind, NaN untold."""
    r_wb = world_from_body(0.0, math.radians(PITCH_DEG), 0.0)
    sun = sun_in_camera(SkySpec(sun_elevation_deg=2.0, sun_azimuth_deg=0.0), r_wb, Mount().body_from_camera())
    spread = sun_glare(np.ones(ROWS.shape), np.ones(ROWS.shape, bool), CAM, GLARE, sun)
    assert glare_to_sky(CAM, GLARE, sun, CAM.pixel_rays()) == pytest.approx(spread, rel=1e-9)
    seen = visibility.measure(_image(0.7, 0.35), CAM, G, sensor=GLARE, sun_cam=sun)
    on_row = spread[60] * (61.0 - V_HORIZON) + spread[61] * (V_HORIZON - 60.0)  # the glare along row 60.3
    assert seen.horizon_glare == pytest.approx(on_row.mean(), rel=0.02) and seen.horizon_glare > 1.0
    behind = sun_in_camera(SkySpec(sun_elevation_deg=2.0, sun_azimuth_deg=180.0), r_wb, Mount().body_from_camera())
    assert visibility.measure(_image(0.7, 0.35), CAM, G, sensor=GLARE, sun_cam=behind).horizon_glare == 0.0
    assert math.isnan(visibility.measure(_image(0.7, 0.35), CAM, G).horizon_glare)


def test_a_horizon_lost_in_the_suns_glare_is_hidden_not_failed():
    """The sun 3 deg above the horizon, its halo added to the frame and clipped by the sensor: the
    check fails, and the frame is flagged glare-hidden (not shown, not a failure); the same failure
    without glare stays one."""
    r_wb = world_from_body(0.0, math.radians(PITCH_DEG), 0.0)
    sun = sun_in_camera(SkySpec(sun_elevation_deg=3.0, sun_azimuth_deg=0.0), r_wb, Mount().body_from_camera())
    base = _image(0.7, 0.35)
    veiled = np.clip(base + sun_glare(base, SKY, CAM, BLINDING, sun), 0.0, 1.0).astype(np.float32)
    assert np.mean(veiled[59:62] >= 1.0) > 0.9  # the horizon's rows burnt out
    seen = visibility.measure(veiled, CAM, G, sensor=BLINDING, sun_cam=sun)
    assert seen.horizon_glare >= visibility.GLARE_HIDES and not visibility.passes(pd.DataFrame([seen.to_row()]))[0]
    judged = _summary([seen.to_row()])
    assert judged["glare_hidden"] == 1 and judged["failures"] == [] and judged["shown"] == 0
    # The same failing columns with little glare, or none recorded: a failure, as before.
    for glare in (0.5 * visibility.GLARE_HIDES, math.nan):
        plain = _summary([{**seen.to_row(), "horizon_glare": glare}])
        assert plain["glare_hidden"] == 0 and len(plain["failures"]) == 1
    # Strong glare over a horizon that is still seen at the label: judged and passed, not hidden.
    clear = {**visibility.measure(base, CAM, G).to_row(), "horizon_glare": 5.0}
    assert _summary([clear])["glare_hidden"] == 0 and _summary([clear])["shown"] == 1
