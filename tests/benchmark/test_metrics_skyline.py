"""Scores against the visible skyline, apart from those against the geometric horizon."""

import math

import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.metrics import score_detections, summarize
from horizon_bench.scenes.lines import HorizonLine
from horizon_bench.scenes.sequence import Sequence, read_sequence


def _detections_from(frames: pd.DataFrame, d_roll=0.0, d_pitch=0.0) -> pd.DataFrame:
    """Detections on the true line turned by ``d_roll`` and moved by ``d_pitch`` (degrees)."""
    lines = [HorizonLine.from_roll_pitch(math.radians(r + d_roll), math.radians(p + d_pitch))
             for r, p in zip(frames.gt_roll_deg, frames.gt_pitch_deg, strict=True)]  # fmt: skip
    return pd.DataFrame({
        "frame": frames.frame, "camera": frames.camera, "valid": True,
        "nx": [ln.nx for ln in lines], "ny": [ln.ny for ln in lines], "d": [ln.d for ln in lines],
        "roll_deg": frames.gt_roll_deg + d_roll, "pitch_deg": frames.gt_pitch_deg + d_pitch,
        "score": 1.0, "runtime_s": 1e-4,
    })  # fmt: skip


def _with_skyline(seq: Sequence, pitch_above_deg=0.0, above_px=0.0, below_px=0.0) -> Sequence:
    """The sequence with a recorded skyline: the true line raised by ``pitch_above_deg`` (a ridge's
    line lies above the horizon: smaller pitch of the line), standing ``above_px`` above it."""
    f = seq.frames.copy()
    roll = np.radians(f.gt_roll_deg)
    pitch = np.radians(f.gt_pitch_deg - pitch_above_deg)
    f["skyline_nx"], f["skyline_ny"], f["skyline_d"] = np.sin(roll), np.cos(roll), np.tan(pitch)
    f["skyline_above_px"], f["skyline_below_px"] = above_px, below_px
    return Sequence(seq.root, seq.meta, f)


def test_scores_against_a_skyline_on_the_horizon_equal_the_geometric_ones(analytic_sequence):
    seq = _with_skyline(read_sequence(analytic_sequence))
    s = score_detections(seq, _detections_from(seq.frames, d_roll=2.0, d_pitch=-1.0))
    np.testing.assert_allclose(s.skyline_roll_err_deg, s.roll_err_deg, atol=1e-9)
    np.testing.assert_allclose(s.skyline_pitch_err_deg, s.pitch_err_deg, atol=1e-9)
    summary = summarize(s)
    assert summary["skyline_roll_mae_deg"] == pytest.approx(summary["roll_mae_deg"])
    assert summary["skyline_pitch_mae_deg"] == pytest.approx(summary["pitch_mae_deg"])
    assert summary["skyline_above_frames"] == 0


def test_a_ridge_line_is_scored_apart(analytic_sequence):
    seq = _with_skyline(read_sequence(analytic_sequence), pitch_above_deg=0.4, above_px=3.0)
    s = score_detections(seq, _detections_from(seq.frames))  # exact geometric detections
    assert np.abs(s.pitch_err_deg).max() < 1e-9
    np.testing.assert_allclose(s.skyline_pitch_err_deg, 0.4, atol=1e-9)
    summary = summarize(s)
    assert summary["skyline_above_frames"] == summary["frames"] > 0
    assert summary["skyline_pitch_mae_deg"] == pytest.approx(0.4) and summary["pitch_mae_deg"] < 1e-9


def test_no_skyline_recorded_scores_nan_and_hidden_frames_count_unseen(analytic_sequence):
    seq = read_sequence(analytic_sequence)
    plain = score_detections(seq, _detections_from(seq.frames))
    assert plain.skyline_roll_err_deg.isna().all() and math.isnan(summarize(plain)["skyline_roll_mae_deg"])
    hidden = _with_skyline(read_sequence(analytic_sequence), below_px=4.0)
    s = score_detections(hidden, _detections_from(hidden.frames))
    assert not s.seen.any() and summarize(s)["unseen_frames"] == int(s.visible.sum())


def test_a_ridge_frame_with_no_step_at_the_label_is_scored_when_its_skyline_is_seen(analytic_sequence):
    seq = _with_skyline(read_sequence(analytic_sequence), pitch_above_deg=0.4, above_px=3.0)
    f = seq.frames.copy()
    f["horizon_seen"], f["horizon_noise"] = False, 0.005  # the ridge hides the step at the label
    f["skyline_step"], f["skyline_offset_px"] = 0.3, 0.1
    s = score_detections(Sequence(seq.root, seq.meta, f), _detections_from(f))
    assert s.seen.all() and summarize(s)["unseen_frames"] == 0
    f["skyline_step"] = 0.001  # and not even the skyline shows: unseen
    s = score_detections(Sequence(seq.root, seq.meta, f), _detections_from(f))
    assert not s.seen.any()
