"""The picture check beside the skyline: a ridge above the horizon is judged at its skyline,
a horizon hidden below sky is counted apart (synthetic 160x120 images, no renderer)."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from horizon_bench.render import visibility
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import true_horizon
from horizon_bench.scenes.sequence import Sequence

CAM = Camera(160, 120, 150.0, 150.0, 79.5, 59.5)
V_HORIZON = 60.3
G = camera_down(Attitude(0.0, math.degrees(math.atan((V_HORIZON - CAM.cy) / CAM.fy)), 0.0), Mount())
ROWS = np.arange(CAM.height, dtype=float)[:, None] * np.ones((1, CAM.width))


def _frame(sky_below_row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A bright sky over dark ground whose edge is the mask's own (rows < ``sky_below_row`` are sky)."""
    sky = ROWS < sky_below_row
    return np.where(sky, 0.8, 0.3).astype(np.float32), sky


def _summary(rows: list[dict]) -> dict:
    # A spherical earth seen from 300 m through clear air: every frame must show its edge.
    meta = {"world": {"earth": "spherical"}, "spec": {"sky": {"haze_visibility_km": 1000.0}}}
    frames = pd.DataFrame([{"frame": i, "camera": "cam0", "visible": True, "altitude_m": 300.0, **r}
                           for i, r in enumerate(rows)])  # fmt: skip
    return visibility.summary(Sequence(Path("synthetic"), meta, frames), frames)


def test_a_ridge_above_the_horizon_is_judged_at_its_skyline():
    assert true_horizon(CAM, G).polyline_px[0][:, 1] == pytest.approx(V_HORIZON, abs=1e-6)
    image, sky = _frame(np.full_like(ROWS, V_HORIZON - 5.0))  # a plateau 5 px above the horizon
    seen = visibility.measure(image, CAM, G, 0.0, sky)
    assert seen.edge_offset_px == pytest.approx(-(V_HORIZON - 55.5), abs=0.3)  # the step lies at the ridge
    assert seen.skyline_above_px == pytest.approx(V_HORIZON - 55.5, abs=0.01)
    assert seen.skyline_offset_px == pytest.approx(0.0, abs=0.3) and seen.skyline_step > 0.4
    assert seen.skyline_ny == pytest.approx(1.0) and seen.skyline_d == pytest.approx((55.5 - CAM.cy) / CAM.fy)
    judged = _summary([seen.to_row()])
    assert judged["failures"] == [] and judged["skyline_above"] == 1 and judged["hidden"] == 0
    # Without the mask the same frame has no skyline: its step is 4.8 px off the label, a failure.
    blind = _summary([visibility.measure(image, CAM, G, 0.0).to_row()])
    assert len(blind["failures"]) == 1 and blind["skyline_above"] == 0


def test_sky_below_the_horizon_is_hidden_and_not_judged():
    image, _ = _frame(np.full_like(ROWS, V_HORIZON + 6.0))  # a cloud bank hides the horizon's ground
    _, sky = _frame(np.where(ROWS[0] < 80, V_HORIZON + 6.0, V_HORIZON))
    seen = visibility.measure(image, CAM, G, 0.0, sky)
    assert seen.skyline_below_px == pytest.approx(66.5 - V_HORIZON, abs=0.01)
    judged = _summary([seen.to_row()])
    assert judged["hidden"] == 1 and judged["failures"] == []


def test_a_skyline_on_the_horizon_changes_nothing():
    image, sky = _frame(np.full_like(ROWS, V_HORIZON))
    with_mask, without = visibility.measure(image, CAM, G, 0.0, sky), visibility.measure(image, CAM, G, 0.0)
    for col in ("horizon_contrast", "edge_offset_px", "horizon_step", "horizon_seen"):
        assert getattr(with_mask, col) == getattr(without, col)
    assert abs(with_mask.skyline_above_px) <= 0.5 and with_mask.skyline_below_px <= 0.5
    assert _summary([with_mask.to_row()]) == _summary([without.to_row()])
