"""The render journal: one fsynced line per finished item, folded into frames.parquet at the end
of a run and on resume; a torn last line is ignored (analytic renderer, tiny images)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.journal import Journal, journal_path, read_journal, replay
from horizon_bench.render.dataset import RenderJob, pending, render_pending
from typer.testing import CliRunner

from tests.conftest import made_once

ROOT = Path(__file__).resolve().parents[2]
ARGS = ["generate", "paper-plains", "--frames", "6", "--resolution", "64x48", "--renderer", "analytic"]
# A worker a frame in the run to kill: the analytic renderer is so quick that the workers' starts
# are what leaves time for the kill to land mid-run. The whole run and the reruns take one chunk.
KILLED = [*ARGS, "--chunk-frames", "1"]
runner = CliRunner()


def _cli(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "horizon_bench.benchmark.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, env=env)  # fmt: skip


def _digest(seq: Path) -> dict[str, str]:
    files = [seq / "frames.parquet", *sorted((seq / "images").rglob("*.png")), *sorted((seq / "masks").rglob("*.png"))]
    return {p.relative_to(seq).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def _invoke(*args: str) -> None:
    """A command in this process: for what is not about processes."""
    res = runner.invoke(app, list(args))
    assert res.exit_code == 0, res.output


def _render_whole(folder: Path) -> None:
    _invoke(*ARGS, "--out", str(folder / "whole"))


@pytest.fixture(scope="session")
def whole(tmp_path_factory) -> Path:
    return made_once(tmp_path_factory, "journal-whole", _render_whole) / "whole"


def test_a_run_leaves_no_journal_and_a_complete_table(whole):
    assert not journal_path(whole).exists()
    f = pd.read_parquet(whole / "frames.parquet")
    assert f.image_sha256.notna().all() and len(f) == 12


@pytest.mark.slow
@pytest.mark.parametrize("after", [1, 4, 9])
def test_killed_after_n_items_the_journal_holds_them_and_the_rerun_equals_a_whole_run(whole, tmp_path, after):
    out = tmp_path / "killed"
    proc = _cli(*KILLED, "--out", str(out))
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline and len(read_journal(out)) < after:
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    got = len(read_journal(out))
    assert after <= got < 12  # killed while items were in flight: some journalled, not all
    # The table was not rewritten per image: the finished items are in the journal alone.
    assert pd.read_parquet(out / "frames.parquet").get("image_sha256") is None
    # detect folds the journal in first: every image the killed run finished is detected on.
    _invoke("detect", str(out), "--detector", "ahrs-only")
    assert int(pd.read_parquet(out / "detections/ahrs-only.parquet").valid.sum()) == got
    assert not journal_path(out).exists()
    assert len(pending(out)) == 12 - got
    _invoke(*ARGS, "--out", str(out))
    assert _digest(out) == _digest(whole)


def test_a_torn_line_is_ignored_and_the_next_record_starts_a_line_of_its_own(whole, tmp_path):
    rows = pd.read_parquet(whole / "frames.parquet")
    seq = shutil.copytree(whole, tmp_path / "seq")
    record = {k: rows.loc[0, k] for k in ("frame", "camera", "image", "mask", "image_sha256", "mask_sha256")}
    record = {**{k: (int(v) if k == "frame" else str(v)) for k, v in record.items()}, "sky_fraction": 0.25,
              "exposure_ev": -5.25}  # fmt: skip
    journal_path(seq).write_text(json.dumps(record)[:-7])  # killed in the middle of the line
    assert read_journal(seq) == []
    j = Journal(seq)
    j.append([record])
    j.close()
    assert read_journal(seq) == [record]
    assert replay(seq) == 1 and not journal_path(seq).exists()
    replayed = pd.read_parquet(seq / "frames.parquet")
    assert replayed.loc[0, "sky_fraction"] == 0.25 and replayed.loc[0, "exposure_ev"] == -5.25
    assert rows.exposure_ev.notna().all()  # every rendered item records the EV it was exposed at
    assert replay(seq) == 0


def test_images_known_only_to_the_journal_still_refuse_other_render_settings(tmp_path):
    """A resume that would mix settings is refused even when the table has not caught up yet."""
    from horizon_bench.render.base import renderer_info
    from horizon_bench.render.create import create_or_open
    from horizon_bench.render.settings import render_settings
    from horizon_bench.scenes.spec import load_spec, with_overrides

    spec = with_overrides(load_spec("paper-plains"), frames=2, resolution=(64, 48))
    info = renderer_info("analytic")
    create_or_open(tmp_path, spec, info, render_settings(info, 1, False, False))
    render_pending(tmp_path, RenderJob("analytic", chunk_frames=1))
    rows = read_journal(tmp_path)
    assert rows == []  # folded in at the end of the run
    f = pd.read_parquet(tmp_path / "frames.parquet")
    # Put the run back to "killed before the table was rebuilt": images in the journal only.
    j = Journal(tmp_path)
    j.append([{k: (v.item() if hasattr(v, "item") else v) for k, v in r.items()} for r in _results(f)])
    j.close()
    bare = f.drop(columns=["image_sha256", "mask_sha256"]).assign(image=pd.NA, mask=pd.NA)
    bare.to_parquet(tmp_path / "frames.parquet", index=False)
    with pytest.raises(HorizonBenchError, match="resume with the same settings"):
        create_or_open(tmp_path, spec, info, render_settings(info, 4, False, False))


def _results(f: pd.DataFrame) -> list[dict]:
    cols = ("frame", "camera", "image", "mask", "image_sha256", "mask_sha256", "sky_fraction")
    return [{c: (int(r[c]) if c == "frame" else r[c]) for c in cols} for _, r in f.iterrows()]
