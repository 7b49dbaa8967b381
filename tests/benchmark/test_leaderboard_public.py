"""The leaderboard's public-benchmark section: the horizon benchmark's scores, horizon / no horizon
and the reliability of a detector whose score is a confidence, on a hand-made detection table."""

from __future__ import annotations

import json
import math
import re
import shutil

import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark import leaderboard, scoring
from horizon_bench.benchmark.leaderboard import NEW_CSV_COLUMNS, write_leaderboard
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.core.errors import SequenceError
from horizon_bench.core.tables import frames_path, read_frames, write_detections, write_frames
from horizon_bench.detector.base import Detection, Detector, FrameInput, detector_class, make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.sequence import read_sequence

from tests.benchmark.test_leaderboard_appearance import CSV_COLUMNS
from tests.benchmark.tiny_suite import analytic_suite_sequence, suite_toml, tiny_suite

SUITE = suite_toml("public", "a tiny suite for the public metrics", 4, "160x120",
                   [{"detector": "ahrs-only"}, {"detector": "ettinger", "name": "confident"}])  # fmt: skip


class Confident(Detector):
    """A detector whose score is a confidence (the leaderboard finds it through the suite's detector name)."""

    name = "confident-test"
    confidence = True

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        return Detection(valid=False, score=0.0)


# (frame, camera) -> (valid, roll turned by deg, confidence). Frame 3 is made a frame without a horizon.
PLAN = {
    (0, "cam0"): (True, 0.0, 0.95), (0, "cam1"): (True, 0.0, 0.91),
    (1, "cam0"): (True, 10.0, 0.93), (1, "cam1"): (True, 0.0, 0.15),
    (2, "cam0"): (True, 10.0, 0.12), (2, "cam1"): (False, 0.0, math.nan),
    (3, "cam0"): (True, 0.0, 0.5), (3, "cam1"): (False, 0.0, math.nan),
}  # fmt: skip


def _hand_detections(frames: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for r in frames.itertuples():
        valid, turn, conf = PLAN[(int(r.frame), str(r.camera))]
        roll, pitch = math.radians(r.gt_roll_deg + turn), math.radians(r.gt_pitch_deg)
        nan = math.nan
        rows.append({
            "frame": r.frame, "camera": r.camera, "valid": valid,
            "nx": math.sin(roll) if valid else nan, "ny": math.cos(roll) if valid else nan,
            "d": math.tan(pitch) if valid else nan, "roll_deg": math.degrees(roll) if valid else nan,
            "pitch_deg": math.degrees(pitch) if valid else nan, "score": conf, "runtime_s": 1e-4,
        })  # fmt: skip
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    tmp, suite_file, suite, sha = tiny_suite(tmp_path_factory, "public", SUITE)
    entry = suite.sequences[0]
    root = analytic_suite_sequence(tmp / "data", entry)
    frames = read_frames(frames_path(root))
    assert sorted(PLAN) == sorted(zip(frames.frame.astype(int), frames.camera.astype(str), strict=True))
    frames.loc[frames.frame == 3, "visible"] = False  # no horizon in frame 3 (the truth of the decision)
    write_frames(frames_path(root), frames)
    seq = read_sequence(root)
    run_on_sequence(seq, make_detector("ahrs-only"), "ahrs-only")
    write_detections(root / "detections" / "confident.parquet", _hand_detections(seq.frames))
    (root / "detections" / "confident.json").write_text(json.dumps({"detector": "ettinger", "params": {}}))
    mp = pytest.MonkeyPatch()
    for module in (leaderboard, scoring):
        mp.setattr(module, "detector_class", lambda n: Confident if n == "ettinger" else detector_class(n))
    try:
        for d in suite.detectors:
            score_one(seq, d.label)
        write_leaderboard(suite, suite_file, sha, tmp / "data", tmp / "out", {"cpu": "test", "cores": 2})
    finally:
        mp.undo()
    return tmp / "out", entry.key, seq


def test_the_csv_keeps_its_columns_and_appends_the_new_ones(board):
    out, _, _ = board
    header = (out / "leaderboard.csv").read_text().splitlines()[0]
    assert header.startswith(CSV_COLUMNS + ",") and header.endswith("," + ",".join(NEW_CSV_COLUMNS))
    t = pd.read_csv(out / "leaderboard.csv").set_index("detector")
    c = t.loc["confident"]
    # Visible frames 0-2: three exact lines pass, two turned by 10 deg fail, one miss fails.
    assert c.public_pass_rate == pytest.approx(3 / 6)
    assert c.public_angle_mean_deg == pytest.approx(4.0, abs=1e-5) and c.public_angle_median_deg == 0.0
    assert (c.horizon_tp, c.horizon_fn, c.horizon_fp, c.horizon_tn) == (5, 1, 1, 1)
    assert c.no_horizon_answered_invalid_rate == 0.5
    assert c.horizon_answered_invalid_rate == pytest.approx(1 / 6, rel=1e-5)
    # Bins 0.1-0.2 (0.15 right, 0.12 wrong) and 0.9-1.0 (0.95, 0.91 right, 0.93 wrong), by hand.
    want = (2 * abs(0.5 - 0.135) + 3 * abs(2 / 3 - 0.93)) / 5
    assert c.confidence_frames == 5 and c.ece == pytest.approx(want, rel=1e-5)
    a = t.loc["ahrs-only"]
    assert math.isnan(a.ece) and math.isnan(a.confidence_frames)  # not a confidence
    assert a.horizon_fp + a.horizon_tn == 2 and a.horizon_tp + a.horizon_fn == 6


def test_the_hesse_error_is_the_distance_difference_by_hand(board):
    out, _, seq = board
    det = _hand_detections(seq.frames)
    gaps = []
    for r, g in zip(det.itertuples(), seq.frames.itertuples(), strict=True):
        if not (r.valid and g.visible):
            continue
        cam = seq.calibration(str(r.camera)).camera

        def rho(nx, ny, d, cam=cam):  # the origin's distance from two pixel points of the line
            p = np.array([d * nx * cam.fx + cam.cx, d * ny * cam.fy + cam.cy])
            a = np.array([ny * cam.fx, -nx * cam.fy])
            return abs(a[0] * p[1] - a[1] * p[0]) / np.linalg.norm(a)

        gaps.append(abs(rho(r.nx, r.ny, r.d) - rho(g.gt_nx, g.gt_ny, g.gt_d)))
    t = pd.read_csv(out / "leaderboard.csv").set_index("detector")
    assert t.loc["confident"].public_hesse_mean_px == pytest.approx(np.mean(gaps), rel=1e-5)
    assert np.max(gaps) > 1.0  # the turned lines are off in distance too


def test_the_markdown_and_the_page_show_the_section(board):
    out, key, _ = board
    md = (out / "LEADERBOARD.md").read_text()
    assert "## Public benchmark metrics" in md
    assert "| sequence | detector | pass | angle mean deg | angle median deg | Hesse mean px |" in md
    assert f"| {key} | confident | 50.0% | 4.00 | 0.00 |" in md
    assert f"| {key} | confident | 5 | 1 | 1 | 1 | 50.0% | 16.7% |" in md
    assert "`confident`: ECE 0.304 over 5 detections." in md
    assert "| 0.1-0.2 | 2 | 0.135 | 50.0% |" in md and "| 0.9-1.0 | 3 | 0.930 | 66.7% |" in md
    assert "| 0.0-0.1 | 0 | - | - |" in md
    assert "`ahrs-only`: ECE" not in md
    page = (out / "leaderboard.html").read_text()
    assert "href='#s-public'" in page and "<h2>Public benchmark metrics</h2>" in page
    cells = re.search(r"<td>0\.9-1\.0</td>((?:<td[^>]*>[^<]*</td>){3})", page)
    assert cells and re.findall(r">([^<]*)</td>", cells.group(1)) == ["3", "0.930", "66.7%"]
    assert "data-sort='0.6666666666666666'>66.7%" in page  # percentages sort by their value
    assert "ECE 0.304 over 5 detections." in page


def test_the_score_summary_holds_the_new_keys_and_the_reliability(board):
    _, _, seq = board
    summary = json.loads((seq.root / "scores" / "confident.json").read_text())
    assert summary["public_pass_rate"] == 0.5 and summary["horizon_fp"] == 1 and summary["horizon_tn"] == 1
    bins = summary["reliability"]["bins"]
    assert [b["count"] for b in bins] == [0, 2, 0, 0, 0, 0, 0, 0, 0, 3]
    assert summary["reliability"]["ece"] == pytest.approx((2 * abs(0.5 - 0.135) + 3 * abs(2 / 3 - 0.93)) / 5)
    assert "reliability" not in json.loads((seq.root / "scores" / "ahrs-only.json").read_text())
    per_frame = pd.read_parquet(seq.root / "scores" / "confident.parquet")
    turned = per_frame[per_frame.frame.isin([1, 2]) & (per_frame.camera == "cam0")]
    np.testing.assert_allclose(turned.angle_err_deg, 10.0, atol=1e-9)  # square pixels: the turn put in


def test_a_confidence_outside_zero_one_stops_score_naming_the_table(board, tmp_path):
    _, _, seq = board
    root = tmp_path / "s"
    shutil.copytree(seq.root, root)
    det = _hand_detections(seq.frames)
    det.loc[0, "score"] = 1.5
    write_detections(root / "detections" / "confident.parquet", det)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(scoring, "detector_class", lambda n: Confident)
        with pytest.raises(SequenceError, match=r"confident\.parquet: score \(confidence\) = 1\.5 .*\[0, 1\]"):
            score_one(read_sequence(root), "confident")
