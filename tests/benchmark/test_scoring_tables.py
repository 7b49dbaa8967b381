"""Scoring reads detections through the typed reader: a malformed table stops ``score`` with one
line naming the file and the column, and writes no scores."""

import shutil
import threading

import pandas as pd
import pytest
from horizon_bench.benchmark.cli import run_cli
from horizon_bench.benchmark.scoring import score_sequence
from horizon_bench.core import tables
from horizon_bench.core.journal import JOURNAL_NAME
from horizon_bench.core.locking import LOCK_NAME, SequenceBusyError, sequence_lock
from horizon_bench.scenes.sequence import read_sequence


@pytest.fixture
def detected(analytic_sequence, tmp_path):
    seq = shutil.copytree(analytic_sequence, tmp_path / "seq")
    assert run_cli(["detect", str(seq), "--detector", "ahrs-only"]) == 0
    return seq


def _score_error(seq, capsys) -> str:
    capsys.readouterr()
    assert run_cli(["score", str(seq)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err.rstrip("\n")


@pytest.mark.parametrize(
    ("change", "says"),
    [
        (lambda t: t.drop(columns=["valid"]), "not a detections table, missing column(s) valid"),
        (lambda t: t.assign(valid=t.valid.map({True: "yes", False: "no"})),
         "column 'valid' of the detections table is large_string, must be boolean"),
        (lambda t: t.assign(nx=t.nx.astype(str)),
         "column 'nx' of the detections table is large_string, must be number"),
    ],
)  # fmt: skip
def test_a_malformed_detection_table_stops_score_with_one_line(detected, capsys, change, says):
    path = tables.detections_path(detected, "ahrs-only")
    change(pd.read_parquet(path)).to_parquet(path, index=False)
    assert _score_error(detected, capsys) == f"error: {path}: {says}"
    assert not tables.scores_path(detected, "ahrs-only").exists()


def test_a_detection_table_that_is_not_parquet_stops_score_with_one_line(detected, capsys):
    path = tables.detections_path(detected, "ahrs-only")
    path.write_text("frame,camera,valid\n0,cam0,true\n")
    assert _score_error(detected, capsys).startswith(f"error: {path}: not a readable Parquet table (")


def test_scores_written_by_score_read_back_as_a_scores_table(detected, capsys):
    assert run_cli(["score", str(detected)]) == 0
    scores = tables.read_scores(tables.scores_path(detected, "ahrs-only"))
    frames = tables.read_frames(tables.frames_path(detected))
    assert len(scores) == len(frames) and scores.valid.dtype == bool
    assert list(scores[["frame", "camera"]].itertuples(index=False)) == list(
        frames[["frame", "camera"]].itertuples(index=False)
    )


def test_score_sequence_from_python_takes_the_lock_and_folds_in_the_journal(detected):
    by_path = score_sequence(detected)
    assert list(by_path) == ["ahrs-only"] and by_path["ahrs-only"]["frames"] > 0
    assert (detected / LOCK_NAME).read_text() == ""  # taken and let go
    # A Sequence is scored at its root; inside a run that holds the lock (a suite) it nests.
    with sequence_lock(detected, what="suite"):
        assert score_sequence(read_sequence(detected), ["ahrs-only"]) == by_path
    # Another run's lock: refused without waiting, and after a bounded wait.
    held, done = threading.Event(), threading.Event()

    def other_run():
        with sequence_lock(detected, what="other"):
            held.set()
            done.wait(30)

    t = threading.Thread(target=other_run)
    t.start()
    try:
        held.wait(30)
        with pytest.raises(SequenceBusyError, match=r"in use by another run \(pid \d+ other\)"):
            score_sequence(detected)
        with pytest.raises(SequenceBusyError, match=r"after waiting 0.3 s"):
            score_sequence(detected, wait=0.3)
    finally:
        done.set()
        t.join()
    # An empty journal, as a killed render leaves one, is folded in (and removed) before reading.
    (detected / JOURNAL_NAME).write_bytes(b"")
    assert score_sequence(detected) == by_path
    assert not (detected / JOURNAL_NAME).exists()


def test_score_prints_the_public_benchmark_and_writes_its_columns(detected, capsys):
    capsys.readouterr()
    assert run_cli(["score", str(detected)]) == 0
    out = capsys.readouterr().out
    summary = score_sequence(detected)["ahrs-only"]  # the same inputs: read back, not recomputed
    assert "horizon benchmark" in out and "Hesse px" in out
    row = next(line for line in out.splitlines() if "ahrs-only" in line and "%" in line and "TP" not in line)
    cells = [c.strip() for c in row.strip("│ ").split("│")]
    assert cells[1] == f"{100 * summary['public_pass_rate']:.1f}%"
    assert cells[2] == f"{summary['public_angle_mean_deg']:.2f}"
    assert cells[4] == f"{summary['public_hesse_mean_px']:.2f}"
    # Every frame of the analytic sequence shows its horizon: no negatives; ahrs-only gives no confidence.
    assert cells[5:] == [str(summary["horizon_tp"]), str(summary["horizon_fn"]), "0", "0", "-"]
    scores = tables.read_scores(tables.scores_path(detected, "ahrs-only"))
    assert {"angle_err_deg", "hesse_err_px", "hesse_err_share"} <= set(scores.columns)
    assert scores.angle_err_deg.between(0.0, 90.0).all() and (scores.hesse_err_px >= 0).all()
