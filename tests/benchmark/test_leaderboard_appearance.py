"""The leaderboard reports each sequence's appearance (``benchmark.appearance``) in the Markdown,
the HTML and appearance.csv, and leaves leaderboard.csv's columns as they were."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest
from horizon_bench.benchmark.appearance import ISSUE_STATISTICS, STATISTICS, sequence_appearance
from horizon_bench.benchmark.leaderboard import frames_shown, write_leaderboard
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.benchmark.suite import sequence_dir
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.sequence import read_sequence

from tests.benchmark.test_appearance import appearance_sequence
from tests.benchmark.tiny_suite import suite_toml, tiny_suite

SUITE = suite_toml("looks", "a tiny suite for the appearance tables", 3, "96x72", [{"detector": "ahrs-only"}])
# leaderboard.csv's columns before the appearance was added: they must not change.
CSV_COLUMNS = (
    "sequence,preset,ahrs,seed,detector,frames,valid_frames,unseen_frames,roll_mae_deg,pitch_mae_deg,"
    "mask_error_pct,auc_hlw,auc_hlw_published,success_1deg,roll_jitter_deg,att_roll_mae_deg,att_pitch_mae_deg,"
    "ms_per_frame,roll_median_deg,pitch_median_deg,roll_p95_deg,pitch_p95_deg,success_0.5deg,success_2deg,"
    "no_detection_rate,center_mae_px"
)


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    tmp, suite_file, suite, sha = tiny_suite(tmp_path_factory, "looks", SUITE)
    entry = suite.sequences[0]
    root = shutil.copytree(appearance_sequence(tmp_path_factory), sequence_dir(tmp / "data", entry))
    seq = read_sequence(root)
    run_on_sequence(seq, make_detector("ahrs-only"), "ahrs-only")
    score_one(seq, "ahrs-only")
    write_leaderboard(suite, suite_file, sha, tmp / "data", tmp / "out", {"cpu": "test CPU", "cores": 2})
    return tmp / "out", sequence_appearance(seq.root), entry.key


def test_the_leaderboard_reports_the_appearance_medians(board):
    out, looks, _ = board
    assert looks["frames"] == 3 and looks["in_band"]["ground_edges"] is False
    md = (out / "LEADERBOARD.md").read_text()
    assert "| | " + " | ".join(ISSUE_STATISTICS) + " |" in md
    cells = " | ".join(
        f"{looks['medians'][s]:.3g} {'in' if looks['in_band'][s] else '**out**'}" for s in ISSUE_STATISTICS
    )
    assert f"| median over 3 frames | {cells} |" in md
    assert "| real footage, 10-90 % | 0.2-0.7 | <= 0.19 | <= 0.28 | <= 0.6 | 0.02-0.13 |" in md
    html = (out / "leaderboard.html").read_text()
    assert "<th scope='col'>appearance</th>" in html and "real footage, 10-90 %" in html
    assert "<strong>out</strong>" in html


def test_appearance_csv_beside_an_unchanged_leaderboard_csv(board):
    out, looks, key = board
    # Columns only ever come after the existing ones (the skyline scores are the newest).
    assert (out / "leaderboard.csv").read_text().splitlines()[0].startswith(CSV_COLUMNS + ",")
    table = pd.read_csv(out / "appearance.csv")
    assert list(table.sequence) == [key] and list(table.preset) == ["paper-plains"] and table.frames[0] == 3
    for s in STATISTICS:
        assert table[s][0] == pytest.approx(looks["medians"][s], rel=1e-5, abs=1e-9)
    assert [bool(table[f"{s}_in_band"][0]) for s in ISSUE_STATISTICS] == [looks["in_band"][s] for s in ISSUE_STATISTICS]
    # The newest column last: the images left out for showing no horizon (none here).
    assert list(table.columns)[-1] == "no_horizon_images" and table.no_horizon_images[0] == 0


def test_the_medians_say_how_many_images_they_leave_out():
    assert frames_shown({"frames": 13, "no_horizon_images": 35}) == "13 frames; 35 images without a horizon left out"
    assert frames_shown({"frames": 3, "no_horizon_images": 0}) == "3 frames"
