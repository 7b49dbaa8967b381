"""The dataset writer: resumable after a kill, deterministic, checksummed (Blender, tiny images)."""

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from horizon_bench.render.blender import INSTALL_HINT, require_bpy
from horizon_bench.render.dataset import chunks, pending
from horizon_bench.render.journal import journal_path, read_journal
from horizon_bench.scenes.errors import HorizonBenchError

GENERATE = ["generate", "sea", "--frames", "4", "--resolution", "64x48", "--samples", "1", "--chunk-frames", "1"]


def _cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "horizon_bench.benchmark.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, **kw)  # fmt: skip


def _in_table(path) -> int:
    f = pd.read_parquet(path / "frames.parquet")
    return int(f["image_sha256"].notna().sum()) if "image_sha256" in f else 0


def _rendered(path) -> int:
    """Items recorded so far: in the journal (a run in progress) or the table."""
    try:
        return len(read_journal(path)) + _in_table(path)
    except Exception:
        return 0


def test_chunks_keep_the_cameras_of_a_frame_together():
    items = [(f, c) for f in range(5) for c in ("cam0", "cam1")]
    parts = chunks(items, 2)
    assert [len(p) for p in parts] == [4, 4, 2]
    assert [item for part in parts for item in part] == items


def test_missing_bpy_is_one_clear_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "bpy", None)
    with pytest.raises(HorizonBenchError) as err:
        require_bpy()
    assert str(err.value) == INSTALL_HINT and "pip install" in INSTALL_HINT


def test_a_killed_generation_resumes_to_the_same_result(tmp_path):
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert _cli(*GENERATE, "--out", str(whole)).wait(timeout=300) == 0
    proc = _cli(*GENERATE, "--out", str(killed))
    deadline = time.time() + 240
    while _rendered(killed) < 3 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert proc.poll() is None, "the run finished before it could be interrupted"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # Killed between journal and table: the finished items are in the journal only.
    recorded = read_journal(killed)
    assert len(recorded) >= 3 and _in_table(killed) == 0
    # A kill in the middle of a journal line leaves half a record: it is ignored.
    with open(journal_path(killed), "a", encoding="utf-8") as fh:
        fh.write('{"frame": 3, "camera": "cam0", "image": "images/cam0/0000')
    journal = journal_path(killed).read_bytes()
    left = pending(killed)  # folds the journal into the table
    assert 0 < len(left) < 8 and len(left) == 8 - len(recorded)
    assert _in_table(killed) == len(recorded) and not journal_path(killed).exists()
    # Killed after the table was rebuilt but before the journal went: replaying it again changes nothing.
    table = (killed / "frames.parquet").read_bytes()
    journal_path(killed).write_bytes(journal)
    assert pending(killed) == left and (killed / "frames.parquet").read_bytes() == table
    assert _cli(*GENERATE, "--out", str(killed)).wait(timeout=300) == 0
    a = pd.read_parquet(whole / "frames.parquet")
    b = pd.read_parquet(killed / "frames.parquet")
    pd.testing.assert_series_equal(a.image_sha256, b.image_sha256)
    pd.testing.assert_series_equal(a.mask_sha256, b.mask_sha256)
    assert (whole / "frames.parquet").read_bytes() == (killed / "frames.parquet").read_bytes()
    assert pending(killed) == []
    # A damaged file is found by its checksum and rendered again, alone.
    (killed / b.image[0]).write_bytes(b"not a png")
    assert pending(killed) == [(0, "cam0")]
    assert _cli(*GENERATE, "--out", str(killed)).wait(timeout=300) == 0
    assert pd.read_parquet(killed / "frames.parquet").image_sha256[0] == a.image_sha256[0]


def test_parallel_workers_render_the_same_images(tmp_path):
    args = ["generate", "hills", "--frames", "2", "--resolution", "48x36", "--samples", "1", "--chunk-frames", "1"]
    one, two = tmp_path / "one", tmp_path / "two"
    assert _cli(*args, "--out", str(one)).wait(timeout=300) == 0
    assert _cli(*args, "--out", str(two), "--workers", "2").wait(timeout=300) == 0
    a = pd.read_parquet(one / "frames.parquet")
    b = pd.read_parquet(two / "frames.parquet")
    assert a.image_sha256.notna().all()
    pd.testing.assert_series_equal(a.image_sha256, b.image_sha256)
    pd.testing.assert_series_equal(a.mask_sha256, b.mask_sha256)
