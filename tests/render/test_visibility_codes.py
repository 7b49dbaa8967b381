"""The picture check on stored code values: a table per code undoes the tone curve, the same
numbers as the curve's inverse on every pixel (synthetic 160x120 images, no renderer)."""

import math
from dataclasses import asdict

import numpy as np
import pytest
from horizon_bench.render import visibility
from horizon_bench.render.camera_response import linear_signal, tone_curve
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera

CAM = Camera(160, 120, 150.0, 150.0, 79.5, 59.5)
V_HORIZON = 60.3
G = camera_down(Attitude(0.0, math.degrees(math.atan((V_HORIZON - CAM.cy) / CAM.fy)), 0.0), Mount())
ROWS = np.arange(CAM.height, dtype=float)[:, None] * np.ones((1, CAM.width))
SKY = ROWS < V_HORIZON


@pytest.mark.parametrize("response", ["srgb", "gamma", "film"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_every_codes_linear_signal_is_the_curves_inverse(response, dtype):
    top = np.iinfo(dtype).max
    table = visibility.linear_of_codes(response, 1.9, top)
    codes = np.arange(top + 1)
    assert table.dtype == np.float32 and not table.flags.writeable
    # The inverse, from the curve's own formula: each code's signal maps back onto that code.
    assert np.allclose(tone_curve(table.astype(np.float64), response, 1.9), codes / top, rtol=0, atol=2e-6)
    image = np.random.default_rng(2).integers(0, top + 1, (40, 30)).astype(dtype)
    via_formula = linear_signal(visibility.full_scale(image), response, 1.9).astype(np.float32)
    assert np.array_equal(table[image], via_formula)


@pytest.mark.parametrize("response", ["srgb", "film"])
def test_the_check_of_a_stored_image_is_the_check_of_its_values(response):
    linear = np.where(SKY, 0.6, 0.2) + np.random.default_rng(3).normal(0.0, 0.01, ROWS.shape)
    image = np.rint(tone_curve(linear, response) * 65535).astype(np.uint16)
    stored = visibility.measure(image, CAM, G, 0.0, SKY, response)
    as_values = visibility.measure(visibility.full_scale(image), CAM, G, 0.0, SKY, response)  # float: no table
    assert stored.horizon_seen and abs(stored.edge_offset_px) < 1.0
    assert asdict(stored) == asdict(as_values)


def test_a_table_is_for_8_or_16_bit_codes():
    with pytest.raises(ValueError, match="max_code = 1023"):
        visibility.linear_of_codes("film", 2.2, 1023)
