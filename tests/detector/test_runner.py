import json
import shutil
from importlib.metadata import EntryPoint

import numpy as np
import pandas as pd
import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.version import source_sha256
from horizon_bench.detector import base, runner
from horizon_bench.detector.base import Detection, Detector, FrameInput, make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.lines import wrap_deg
from horizon_bench.scenes.sequence import DETECTION_COLUMNS, read_sequence


def test_detections_have_the_design_columns_and_are_accurate(analytic_sequence, tmp_path):
    seq_dir = shutil.copytree(analytic_sequence, tmp_path / "seq")
    seq = read_sequence(seq_dir)
    res = run_on_sequence(seq, make_detector("gradient-sampling"))
    table = pd.read_parquet(res.path)
    assert set(DETECTION_COLUMNS) <= set(table.columns) and len(table) == len(seq.frames)
    merged = table.merge(seq.frames, on=["frame", "camera"], suffixes=("", "_gt"))
    assert merged.valid.all()
    # paper-plains' prior is 4-7 deg off; the search brings it within a step of the truth.
    assert np.abs(wrap_deg(merged.roll_deg - merged.gt_roll_deg)).max() < 1.0
    assert np.abs(merged.pitch_deg - merged.gt_pitch_deg).max() < 0.6
    meta = json.loads((seq_dir / "detections" / "gradient-sampling.json").read_text())
    assert meta["params"]["samples"] == 20
    again = run_on_sequence(read_sequence(seq_dir), make_detector("gradient-sampling"))
    assert again.up_to_date


class _Interrupting(Detector):
    name = "interrupting"

    def __init__(self, inner: Detector, after: int):
        super().__init__(inner.params)
        self.inner, self.after, self.calls = inner, after, 0
        self.name = inner.name

    def detect(self, image, frame: FrameInput) -> Detection:
        self.calls += 1
        if self.calls > self.after:
            raise KeyboardInterrupt
        return self.inner.detect(image, frame)


def test_an_interrupted_run_resumes_and_equals_an_uninterrupted_one(analytic_sequence, tmp_path):
    a = shutil.copytree(analytic_sequence, tmp_path / "a")
    b = shutil.copytree(analytic_sequence, tmp_path / "b")
    full = pd.read_parquet(run_on_sequence(read_sequence(a), make_detector("gradient-sampling")).path)
    with pytest.raises(KeyboardInterrupt):
        run_on_sequence(read_sequence(b), _Interrupting(make_detector("gradient-sampling"), 7), flush_every=3)
    assert (b / "detections" / "gradient-sampling.partial.parquet").is_file()
    assert not (b / "detections" / "gradient-sampling.parquet").exists()
    res = run_on_sequence(read_sequence(b), make_detector("gradient-sampling"), flush_every=3)
    assert res.skipped == 6
    resumed = pd.read_parquet(res.path)
    cols = [c for c in full.columns if c != "runtime_s"]
    pd.testing.assert_frame_equal(full[cols], resumed[cols])


def test_a_change_to_the_detectors_code_recomputes_the_table(analytic_sequence, tmp_path, monkeypatch):
    seq_dir = shutil.copytree(analytic_sequence, tmp_path / "seq")
    run_on_sequence(read_sequence(seq_dir), make_detector("ahrs-only"))
    meta = json.loads((seq_dir / "detections" / "ahrs-only.json").read_text())
    assert meta["code_sha256"] == source_sha256(*runner.CODE_DIRS)
    assert run_on_sequence(read_sequence(seq_dir), make_detector("ahrs-only")).up_to_date
    monkeypatch.setattr(runner, "source_sha256", lambda *dirs: "0" * 64)  # as if a detector's source changed
    res = run_on_sequence(read_sequence(seq_dir), make_detector("ahrs-only"))
    assert not res.up_to_date and res.skipped == 0 and res.rows == len(read_sequence(seq_dir).frames)


def test_the_source_digest_follows_every_file_under_a_directory(tmp_path):
    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "pkg" / "sub" / "b.py").write_text("y = 2\n")
    first = source_sha256(tmp_path / "pkg")
    source_sha256.cache_clear()
    assert source_sha256(tmp_path / "pkg") == first
    (tmp_path / "pkg" / "sub" / "b.py").write_text("y = 3\n")
    source_sha256.cache_clear()
    assert source_sha256(tmp_path / "pkg") != first


def test_labels_only_sequence_is_refused(tmp_path):
    from horizon_bench.benchmark.cli import app
    from typer.testing import CliRunner

    CliRunner().invoke(
        app, ["generate", "sea", "--labels-only", "--frames", "2", "--resolution", "32x24", "--out", str(tmp_path)]
    )
    with pytest.raises(HorizonBenchError, match="no images"):
        run_on_sequence(read_sequence(tmp_path), make_detector("ahrs-only"))


class PluginDetector(Detector):
    """A user's detector: the horizon straight through the principal point."""

    name = "plugin-level"

    def detect(self, image, frame):
        from horizon_bench.scenes.lines import HorizonLine

        return Detection(valid=True, line=HorizonLine(0.0, 1.0, 0.0))


def test_user_detectors_plug_in_through_an_entry_point(monkeypatch):
    ep = EntryPoint("plugin-level", f"{__name__}:PluginDetector", base.ENTRY_POINT_GROUP)
    monkeypatch.setattr(base, "entry_points", lambda group: [ep] if group == base.ENTRY_POINT_GROUP else [])
    assert "plugin-level" in base.available()
    det = make_detector("plugin-level")
    assert isinstance(det, PluginDetector)
    with pytest.raises(HorizonBenchError, match="--detector"):
        make_detector("no-such-detector")


@pytest.mark.parametrize("before", ["nothing", "another detector's tables"])
def test_a_failed_run_leaves_a_detection_whole_or_absent(analytic_sequence, tmp_path, before):
    from horizon_bench.core.images import write_png

    seq_dir = shutil.copytree(analytic_sequence, tmp_path / "seq")
    out = seq_dir / "detections"
    if before != "nothing":
        run_on_sequence(read_sequence(seq_dir), make_detector("ahrs-only"), "d")
    kept = {p.name: p.read_bytes() for p in out.iterdir()} if out.is_dir() else {}
    s = read_sequence(seq_dir)
    write_png(seq_dir / s.frames.image[0], np.zeros((10, 10), np.uint8))  # the first row fails
    with pytest.raises(HorizonBenchError, match="frame 0"):
        run_on_sequence(s, make_detector("gradient-sampling"), "d")
    # Nothing of the failed run: no JSON without its table, no other run's JSON beside a table.
    assert ({p.name: p.read_bytes() for p in out.iterdir()} if out.is_dir() else {}) == kept


def test_a_sequence_directory_is_detected_under_its_lock_and_within_a_held_one(analytic_sequence, tmp_path):
    import fcntl
    import os

    from horizon_bench.core.locking import LOCK_NAME, SequenceBusyError, sequence_lock

    seq_dir = shutil.copytree(analytic_sequence, tmp_path / "seq")
    res = run_on_sequence(str(seq_dir), make_detector("ahrs-only"))  # a path alone: Python needs nothing else
    assert res.rows == len(read_sequence(seq_dir).frames) and not res.up_to_date
    with sequence_lock(seq_dir, False, "a suite"):  # the caller holds it: taken again, not refused
        assert run_on_sequence(read_sequence(seq_dir), make_detector("ahrs-only")).up_to_date
    # Held by another (another open file description, as another process would hold it): refused.
    fd = os.open(seq_dir / LOCK_NAME, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(SequenceBusyError):
            run_on_sequence(seq_dir, make_detector("ahrs-only"), "other")
    finally:
        os.close(fd)
    assert not (seq_dir / "detections" / "other.parquet").exists()
