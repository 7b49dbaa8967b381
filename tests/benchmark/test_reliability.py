"""Reliability bins and the expected calibration error on hand-made confidences."""

import math

import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.reliability import (
    confidence_rows,
    expected_calibration_error,
    is_right,
    reliability_table,
)
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.detector.base import RIGHT_DEG, RIGHT_HEIGHT_SHARE


def test_bins_of_hand_made_confidences():
    conf = [0.05, 0.12, 0.15, 0.3, 0.95, 0.91, 1.0, 0.0]
    right = [False, True, False, True, True, True, False, False]
    t = reliability_table(conf, right)
    assert list(t["count"]) == [2, 2, 0, 1, 0, 0, 0, 0, 0, 3]  # 0.3 opens its bin, 1.0 closes the last
    np.testing.assert_allclose(t.bin_lo, np.arange(10) / 10)
    np.testing.assert_allclose(t.bin_hi, np.arange(1, 11) / 10)
    assert t.mean_confidence[0] == pytest.approx(0.025) and t.share_right[0] == 0.0
    assert t.mean_confidence[1] == pytest.approx(0.135) and t.share_right[1] == 0.5
    assert t.mean_confidence[9] == pytest.approx(2.86 / 3) and t.share_right[9] == pytest.approx(2 / 3)
    assert math.isnan(t.mean_confidence[2]) and math.isnan(t.share_right[2])
    # ECE by hand: |0 - 0.025| * 2 + |0.5 - 0.135| * 2 + |1 - 0.3| * 1 + |2/3 - 2.86/3| * 3, over 8.
    want = (2 * 0.025 + 2 * 0.365 + 0.7 + 3 * abs(2 / 3 - 2.86 / 3)) / 8
    assert expected_calibration_error(t) == pytest.approx(want)


def test_a_calibrated_confidence_has_a_small_ece():
    gen = np.random.default_rng(5)
    conf = gen.uniform(0.0, 1.0, 20000)
    right = gen.uniform(0.0, 1.0, conf.size) < conf  # right with the stated probability
    assert expected_calibration_error(reliability_table(conf, right)) < 0.02
    always = expected_calibration_error(reliability_table(conf, np.ones(conf.size, bool)))
    assert always == pytest.approx(1.0 - conf.mean(), abs=1e-9)  # never right above its confidence


def test_no_detection_gives_empty_bins_and_no_ece():
    t = reliability_table([], [])
    assert t["count"].sum() == 0 and math.isnan(expected_calibration_error(t))


@pytest.mark.parametrize("bad", [1.2, -0.1, float("nan")])
def test_a_confidence_outside_zero_one_is_refused(bad):
    with pytest.raises(InvalidParameterError, match=r"score \(confidence\).*\[0, 1\]"):
        reliability_table([0.5, bad], [True, False])


def test_right_is_within_both_limits():
    angle = [RIGHT_DEG, RIGHT_DEG * 1.01, 0.0, 0.0, np.nan]
    share = [0.0, 0.0, RIGHT_HEIGHT_SHARE, RIGHT_HEIGHT_SHARE * 1.01, 0.0]
    np.testing.assert_array_equal(is_right(angle, share), [True, False, True, False, False])


def test_confidence_rows_take_valid_detections_on_visible_frames():
    scores = pd.DataFrame({
        "frame": [0, 1, 2, 3], "camera": "cam0", "visible": [True, True, False, True],
        "valid": [True, False, True, True], "angle_err_deg": [0.2, np.nan, 0.1, 4.0],
        "hesse_err_share": [0.001, np.nan, 0.0, 0.001],
    })  # fmt: skip
    det = pd.DataFrame({"frame": [3, 2, 1, 0], "camera": "cam0", "score": [0.4, 0.3, 0.2, 0.9]})
    conf, right = confidence_rows(scores, det)
    np.testing.assert_allclose(conf, [0.9, 0.4])
    np.testing.assert_array_equal(right, [True, False])
