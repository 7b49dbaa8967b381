"""``benchmark.search_gain``: the errors per flight segment, counted by hand, and the figures."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
from horizon_bench.benchmark.search_gain import before_after_figure, segment_errors, segment_markdown
from horizon_bench.scenes.spec import load_spec, with_overrides

PNG = b"\x89PNG\r\n\x1a\n"


def _sequence_and_scores():
    # paper-plains flies 20 s straight, then 30 s of turn, at 8 frames a second: frames 0-159 and 160-...
    spec = with_overrides(load_spec("paper-plains"), frames=200)
    frames = pd.DataFrame({"frame": np.arange(200), "camera": "cam0", "t_s": np.arange(200) / 8.0})
    seq = SimpleNamespace(meta={"spec": spec.resolved()}, frames=frames)
    rng = np.random.default_rng(4)
    roll, pitch = rng.normal(0, 2, 200), rng.normal(0, 3, 200)
    scores = pd.DataFrame({"frame": frames.frame, "camera": "cam0", "visible": True, "valid": True, "seen": True,
                           "roll_err_deg": roll, "pitch_err_deg": pitch})  # fmt: skip
    scores.loc[5, "valid"] = False  # a frame without a line does not count
    return seq, {"ahrs-only": scores, "gradient-sampling": scores.assign(roll_err_deg=roll / 4)}, roll, pitch


def test_errors_per_segment_are_the_means_over_each_segments_frames():
    seq, scores, roll, pitch = _sequence_and_scores()
    table = segment_errors(seq, scores)
    assert list(table.segment) == ["straight", "turn"] and list(table.pairs) == [160, 40]
    straight = np.r_[0:5, 6:160]
    assert np.isclose(table.loc[0, "ahrs-only roll"], np.abs(roll[straight]).mean())
    assert np.isclose(table.loc[0, "ahrs-only pitch"], np.abs(pitch[straight]).mean())
    assert np.isclose(table.loc[1, "gradient-sampling roll"], np.abs(roll[160:] / 4).mean())
    md = segment_markdown(table, list(scores))
    assert "| detector | straight (160 pairs) | turn (40 pairs) |" in md and md.count("\n") == 3


def test_one_kind_of_segment_gives_no_table():
    seq, scores, _, _ = _sequence_and_scores()
    seq.frames = seq.frames.iloc[:100]
    assert segment_errors(seq, {k: v.iloc[:100] for k, v in scores.items()}) is None


def test_the_before_and_after_figure_needs_the_prior_and_the_search():
    _, scores, _, _ = _sequence_and_scores()
    assert before_after_figure(scores, "t").startswith(PNG)
    assert before_after_figure({"ahrs-only": scores["ahrs-only"]}, "t") is None


def test_the_fixed_point_datapath_is_compared_with_the_search_of_that_label(monkeypatch):
    import horizon_bench.benchmark.search_gain as gain
    from horizon_bench.benchmark.fxp_compare import Agreement

    calls = []
    monkeypatch.setattr(gain, "compare_sequence", lambda *args: calls.append(args) or Agreement(pairs=2, same=2))
    seq = SimpleNamespace(root="SEQ")
    suite = {"gradient-sampling": ("gradient-sampling", {"samples": 30}),
             "gradient-sampling-nodist": ("gradient-sampling", {"distortion": False}),
             "gradient-sampling-fxp": ("gradient-sampling-fxp", {"formats": "generous", "model": "apy"})}  # fmt: skip
    assert "2 of 2" in gain.fixed_point_note(seq, suite)
    assert calls == [("SEQ", "generous", {"samples": 30}, {"model": "apy"})]
    assert gain.fixed_point_note(seq, {k: v for k, v in suite.items() if k != "gradient-sampling"}) is None
