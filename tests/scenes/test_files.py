"""Atomic writes and the clean-up of writes that a killed process left half done."""

import fcntl
import os
import stat
import threading
import time

import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import atomic_write_bytes, remove_interrupted_writes, remove_interrupted_writes_of
from horizon_bench.core.locking import LOCK_NAME, output_lock, sequence_lock

from tests.conftest import abandoned_write


def test_an_atomic_write_replaces_the_file_with_the_ordinary_mode(tmp_path):
    old = os.umask(0o022)
    try:
        p = atomic_write_bytes(tmp_path / "d" / "x.json", b"1")
        atomic_write_bytes(p, b"22")
    finally:
        os.umask(old)
    assert p.read_bytes() == b"22"
    assert stat.S_IMODE(p.stat().st_mode) == 0o644
    assert sorted(q.name for q in p.parent.iterdir()) == ["x.json"]


def test_only_abandoned_temporaries_are_removed(tmp_path):
    keep = [tmp_path / ".hidden", tmp_path / "notes.tmp", tmp_path / ".x.parquet.short.tmp", tmp_path / "a.parquet"]
    for p in keep:
        p.write_bytes(b"k")
    gone = {abandoned_write(tmp_path / "a.parquet"), abandoned_write(tmp_path / "detections" / "g.json")}
    removed = remove_interrupted_writes(tmp_path)
    assert {str(p) for p in removed} == gone
    assert all(p.exists() for p in keep)
    assert not any(os.path.exists(p) for p in gone)


def test_a_folder_under_its_own_lock_is_left_alone(tmp_path):
    (tmp_path / "inner").mkdir()
    (tmp_path / "inner" / LOCK_NAME).write_bytes(b"")
    theirs = abandoned_write(tmp_path / "inner" / "deeper" / "frames.parquet")
    ours = abandoned_write(tmp_path / "sequence.json")
    assert [str(p) for p in remove_interrupted_writes(tmp_path, skip_below=LOCK_NAME)] == [ours]
    assert os.path.exists(theirs)


def test_taking_the_lock_removes_what_a_killed_holder_left(tmp_path):
    left = abandoned_write(tmp_path / "detections" / "gradient-sampling.json")
    with sequence_lock(tmp_path):
        assert not os.path.exists(left)
        assert sorted(p.name for p in (tmp_path / "detections").iterdir()) == []


def test_a_publisher_removes_only_what_killed_writers_of_its_own_files_left(tmp_path):
    ours = {abandoned_write(tmp_path / "leaderboard.csv"), abandoned_write(tmp_path / "figures" / "a-frame.png")}
    theirs = [abandoned_write(tmp_path / "sweeps" / "x.csv"), abandoned_write(tmp_path / "leaderboard.csv.bak"),
              abandoned_write(tmp_path / "figures" / "b-frame.png")]  # fmt: skip
    (tmp_path / ".leaderboard.csv.short.tmp").write_bytes(b"k")
    targets = [tmp_path / "leaderboard.csv", tmp_path / "figures" / "a-frame.png", tmp_path / "none" / "x.md"]
    assert {str(p) for p in remove_interrupted_writes_of(targets)} == ours
    assert all(os.path.exists(p) for p in theirs) and (tmp_path / ".leaderboard.csv.short.tmp").exists()


def test_an_output_folder_lock_waits_for_its_holder(tmp_path):
    order = []
    held, tried = threading.Event(), threading.Event()

    def holder():
        with output_lock(tmp_path, ["a.csv"], "first"):
            held.set()
            tried.wait(5)
            time.sleep(0.3)  # the second publisher is waiting by now
            order.append("first done")

    t = threading.Thread(target=holder)
    t.start()
    held.wait(5)
    tried.set()
    with output_lock(tmp_path, ["a.csv"], "second"):
        order.append("second in")
    t.join()
    assert order == ["first done", "second in"]
    assert (tmp_path / LOCK_NAME).read_text() == ""  # no finished process named


def test_a_waiting_run_says_whom_it_waits_for(tmp_path, capsys):
    held, go = threading.Event(), threading.Event()

    def holder():
        with sequence_lock(tmp_path, what="first"):
            held.set()
            go.wait(5)
            time.sleep(0.3)

    t = threading.Thread(target=holder)
    t.start()
    held.wait(5)
    go.set()
    with sequence_lock(tmp_path, wait=True):
        pass
    t.join()
    assert f"waiting for another run to finish (pid {os.getpid()} first)" in capsys.readouterr().err


def test_a_lock_file_this_user_cannot_write_still_locks(tmp_path, monkeypatch):
    (tmp_path / LOCK_NAME).write_text("")
    real_open = os.open

    def no_write(path, flags, *mode):  # another user's file: as root the test cannot make one
        if str(path).endswith(LOCK_NAME) and flags & (os.O_RDWR | os.O_WRONLY):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, flags, *mode)

    monkeypatch.setattr(os, "open", no_write)
    with output_lock(tmp_path, ["a.csv"]):
        assert (tmp_path / LOCK_NAME).read_text() == ""  # the pid is not written, the lock is held
        other = real_open(tmp_path / LOCK_NAME, os.O_RDONLY)
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(other)


@pytest.mark.parametrize("link", ["symbolic", "hard", "fifo"])
@pytest.mark.parametrize(
    "lock", [sequence_lock, lambda folder: output_lock(folder, ["a.csv"])], ids=["sequence", "output folder"]
)
def test_a_lock_file_that_is_a_link_is_refused_and_its_target_kept(tmp_path, link, lock):
    victim = tmp_path / "victim.txt"
    victim.write_bytes(b"someone else's\n")
    folder = tmp_path / "seq"
    folder.mkdir()
    if link == "symbolic":
        (folder / LOCK_NAME).symlink_to(victim)
    elif link == "hard":
        os.link(victim, folder / LOCK_NAME)
    else:  # not a file that can hold a pid: truncating it fails (EINVAL) rather than lock
        os.mkfifo(folder / LOCK_NAME)
    with pytest.raises(HorizonBenchError, match=f"^{folder / LOCK_NAME}: .*; remove it$"), lock(folder):
        pass
    assert victim.read_bytes() == b"someone else's\n"
    assert stat.S_ISFIFO((folder / LOCK_NAME).lstat().st_mode) == (link == "fifo")
