"""The dataset writer: resumable after a kill, deterministic, checksummed (Blender, tiny images)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.journal import journal_path, read_journal
from horizon_bench.render.blender import INSTALL_HINT, require_bpy
from horizon_bench.render.dataset import chunks, pending
from typer.testing import CliRunner

from tests.conftest import BLENDER_GENERATE

# One chunk, so one Blender worker: items are still journalled one by one as the worker finishes
# them, so a kill lands with some journalled, not all. Every run here must equal ``whole``.
GENERATE = BLENDER_GENERATE

runner = CliRunner()


def _cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "horizon_bench.benchmark.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, **kw)  # fmt: skip


def _generate(*args: str) -> None:
    """``generate`` in this process (its worker is still a process of its own): for the reruns,
    which are about what is resumed, not about processes."""
    res = runner.invoke(app, [*GENERATE, *args])
    assert res.exit_code == 0, res.output


def _in_table(path) -> int:
    f = pd.read_parquet(path / "frames.parquet")
    return int(f["image_sha256"].notna().sum()) if "image_sha256" in f else 0


def _rendered(path) -> int:
    """Items recorded so far: in the journal (a run in progress) or the table."""
    try:
        return len(read_journal(path)) + _in_table(path)
    except Exception:
        return 0


@pytest.fixture(scope="session")
def whole(blender_whole) -> Path:
    """An uninterrupted ``GENERATE``: what every killed and rerun one must equal, byte for byte
    (``tests.conftest.blender_whole``: rendered once for all the test run's processes and files)."""
    return blender_whole


def _group(pgid: int) -> dict[int, str]:
    """The live (not zombie) processes of the process group ``pgid``: pid -> command line."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, IndexError):
            continue  # gone meanwhile
        if fields[0] != "Z" and int(fields[2]) == pgid:
            found[int(stat.parent.name)] = cmdline
    return found


def _files(root: Path) -> dict[str, int]:
    """Every file under the sequence's images and masks, with its mtime (ns)."""
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for d in ("images", "masks") if (root / d).is_dir()
            for p in (root / d).rglob("*") if p.is_file()}  # fmt: skip


def _tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for d in ("images", "masks") for p in (root / d).rglob("*")
            if p.is_file()}  # fmt: skip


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


@pytest.mark.slow
def test_a_killed_generation_resumes_to_the_same_result(whole, tmp_path):
    killed = tmp_path / "killed"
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
    _generate("--out", str(killed))
    a = pd.read_parquet(whole / "frames.parquet")
    b = pd.read_parquet(killed / "frames.parquet")
    pd.testing.assert_series_equal(a.image_sha256, b.image_sha256)
    pd.testing.assert_series_equal(a.mask_sha256, b.mask_sha256)
    assert (whole / "frames.parquet").read_bytes() == (killed / "frames.parquet").read_bytes()
    assert pending(killed) == []
    # A damaged file is found by its checksum and rendered again, alone.
    (killed / b.image[0]).write_bytes(b"not a png")
    assert pending(killed) == [(0, "cam0")]
    _generate("--out", str(killed))
    assert pd.read_parquet(killed / "frames.parquet").image_sha256[0] == a.image_sha256[0]


# A worker as render.dataset starts one (render.protocol.worker_env), that would live a minute.
_WORKER = (
    "from horizon_bench.render.protocol import die_with_parent; import time;"
    " die_with_parent(); print('ready', flush=True); time.sleep(60)"
)
_PARENT = f"""
import subprocess, sys
from horizon_bench.render.protocol import worker_env
w = subprocess.Popen([sys.executable, "-c", {_WORKER!r}], env=worker_env())
print(w.pid, flush=True)
w.wait()
"""


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="reads the process table in /proc")
@pytest.mark.parametrize("when", ["killed-while-it-runs", "gone-before-it-starts"])
def test_a_worker_dies_with_its_parent(tmp_path, when):
    """A render worker does not outlive its parent: the kernel kills it when the parent dies, and
    one whose parent is gone before it could ask for that (another pid named) leaves at once."""
    from horizon_bench.render.protocol import ORPHANED_EXIT, PARENT_ENV

    if when == "gone-before-it-starts":
        gone = subprocess.Popen([sys.executable, "-c", "pass"])
        gone.wait()
        env = {**os.environ, PARENT_ENV: str(gone.pid)}
        worker = subprocess.run([sys.executable, "-c", _WORKER], env=env, timeout=60)
        assert worker.returncode == ORPHANED_EXIT
        return
    parent = subprocess.Popen([sys.executable, "-c", _PARENT], stdout=subprocess.PIPE, text=True,
                              start_new_session=True)  # fmt: skip
    lines = {parent.stdout.readline().strip() for _ in range(2)}  # the worker's pid; it is running
    assert "ready" in lines
    (pid,) = lines - {"ready"}
    assert int(pid) in _group(parent.pid)
    parent.kill()  # the parent alone, as the OOM killer or kill -9 would
    parent.wait()
    deadline = time.time() + 10
    while _group(parent.pid) and time.time() < deadline:
        time.sleep(0.05)
    assert _group(parent.pid) == {}


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="reads the process table in /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_a_parent_killed_mid_render_leaves_no_worker_and_nothing_more_is_written(whole, tmp_path, sig):
    """Issue #25: the parent alone (not its process group) is killed while its worker renders.
    No process of the run is left, no file is written after, the temporary folders go (the
    worker's and bpy's), and a rerun resumes to the same bytes. SIGTERM stops the run as Ctrl-C
    does: 143 and one line saying so."""
    out, tmp = tmp_path / "killed", tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}  # to see what the run leaves in its temporary folder
    with open(tmp_path / "stderr.txt", "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "horizon_bench.benchmark.cli", *GENERATE, "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=err, start_new_session=True, env=env)  # fmt: skip
    deadline = time.time() + 240
    workers: list[int] = []
    # Kill once an item is journalled and a worker is rendering the next ones.
    while time.time() < deadline and proc.poll() is None:
        workers = [p for p, c in _group(proc.pid).items() if p != proc.pid and "render.worker" in c]
        if workers and read_journal(out):
            break
        time.sleep(0.1)
    done = len(read_journal(out))
    assert proc.poll() is None and workers and 0 < done < 8, "the run finished before it could be interrupted"
    proc.send_signal(sig)
    code = proc.wait(timeout=60)
    deadline = time.time() + 10
    while _group(proc.pid) and time.time() < deadline:
        time.sleep(0.1)
    assert _group(proc.pid) == {}, "a process of the killed run is still alive"
    # Nor any file of the worker elsewhere: its TMPDIR, bpy's and the renderer's folders (a parent
    # killed outright leaves its own bpy folder in TMP/horizon-bench-bpy-UID/PID, which the next
    # process removes: see the end). Under SIGKILL the worker removes what the parent named for it
    # in SEQ/.work/ too, but only if the kernel shows it the parent gone in time (this VM's hand-off
    # to init can lag under load): whatever is left there the next run removes (the end).
    work = out / ".work"
    left = [*out.glob(".work/*"), *(p for g in ("blender_*", "hb-blender-*") for p in out.rglob(g)),
            *(p for p in tmp.rglob("*") if p.name in {str(w) for w in workers})]  # fmt: skip
    if sig == signal.SIGKILL:
        left = [p for p in left if not p.is_relative_to(work)]
    assert left == [], left
    files = _files(out)
    time.sleep(2.0)  # longer than an item takes: a worker left writing would show
    assert _files(out) == files and _rendered(out) >= done  # what was finished is kept
    stderr = (tmp_path / "stderr.txt").read_text()
    if sig == signal.SIGTERM:
        line = "stopped by SIGTERM: what was finished is kept; rerun the same command to resume"
        assert code == 143 and stderr.splitlines().count(line) == 1 and "Traceback" not in stderr, stderr
        assert not (out / ".work").exists()  # the orderly stop removes the folder itself
    else:
        assert code == -signal.SIGKILL
    assert _cli(*GENERATE, "--out", str(out), env=env).wait(timeout=300) == 0
    assert (out / "frames.parquet").read_bytes() == (whole / "frames.parquet").read_bytes()
    assert _tree_bytes(out) == _tree_bytes(whole)
    # What the killed run left (its job files and temporary folders) is gone after the rerun.
    assert not (out / ".work").exists() and not list(tmp.rglob("blender_*")), list(tmp.rglob("*"))


@pytest.mark.slow
def test_parallel_workers_render_the_same_images(whole, tmp_path):
    # One chunk in one worker there (``whole``); here two chunks of two frames, so that the two
    # workers share the work (a chunk is a worker's start: two, not four).
    two, args = tmp_path / "two", list(GENERATE)
    args[args.index("--chunk-frames") + 1] = "2"
    assert _cli(*args, "--out", str(two), "--workers", "2").wait(timeout=300) == 0
    a = pd.read_parquet(whole / "frames.parquet")
    b = pd.read_parquet(two / "frames.parquet")
    assert a.image_sha256.notna().all() and len(a) == 8
    pd.testing.assert_series_equal(a.image_sha256, b.image_sha256)
    pd.testing.assert_series_equal(a.mask_sha256, b.mask_sha256)
    assert _tree_bytes(two) == _tree_bytes(whole)
