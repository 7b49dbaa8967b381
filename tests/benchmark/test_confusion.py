"""Horizon / no horizon counts and rates on a hand-made score table."""

import math

import pandas as pd
import pytest
from horizon_bench.benchmark.confusion import CONFUSION_KEYS, confusion
from horizon_bench.benchmark.metrics import summarize


def _table(visible, valid) -> pd.DataFrame:
    n = len(visible)
    return pd.DataFrame({"frame": range(n), "camera": "cam0", "visible": visible, "valid": valid})


def test_counts_and_rates_of_a_hand_made_table():
    #            TP    TP    FN     FP     TN     TN     TN
    visible = [True, True, True, False, False, False, False]
    valid = [True, True, False, True, False, False, False]
    c = confusion(_table(visible, valid))
    assert (c["horizon_tp"], c["horizon_fn"], c["horizon_fp"], c["horizon_tn"]) == (2, 1, 1, 3)
    assert c["no_horizon_answered_invalid_rate"] == pytest.approx(3 / 4)
    assert c["horizon_answered_invalid_rate"] == pytest.approx(1 / 3)
    assert set(c) == set(CONFUSION_KEYS)


def test_a_sequence_without_no_horizon_frames_has_no_rate_for_them():
    c = confusion(_table([True, True], [True, False]))
    assert (c["horizon_fp"], c["horizon_tn"]) == (0, 0)
    assert math.isnan(c["no_horizon_answered_invalid_rate"]) and c["horizon_answered_invalid_rate"] == 0.5
    assert math.isnan(confusion(_table([False], [False]))["horizon_answered_invalid_rate"])


def test_summarize_keeps_its_keys_and_adds_the_confusion():
    visible = [True, True, False, False]
    t = _table(visible, [True, False, True, False])
    for col in ("roll_err_deg", "pitch_err_deg", "att_roll_err_deg", "att_pitch_err_deg", "mask_error_pct",
                "center_err_px", "hlw_error"):  # fmt: skip
        t[col] = [0.5, float("nan"), 0.5, float("nan")]
    s = summarize(t)
    # The existing keys still cover the visible frames only.
    assert s["frames"] == 2 and s["valid_frames"] == 1 and s["no_detection_rate"] == 0.5
    assert (s["horizon_tp"], s["horizon_fn"], s["horizon_fp"], s["horizon_tn"]) == (1, 1, 1, 1)
    assert s["no_horizon_answered_invalid_rate"] == 0.5
    assert math.isnan(s["public_pass_rate"])  # a table without the public columns
