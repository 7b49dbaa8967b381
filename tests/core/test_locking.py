"""The folder lock: one writer per folder, reentrant within a thread, a bounded wait, and a refusal
that names the holder, also one that has exited while a process it started keeps the lock."""

import fcntl
import os
import signal
import stat
import subprocess
import sys
import threading
import time

import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import remove_interrupted_writes_of
from horizon_bench.core.locking import (
    BUSY_ADVICE,
    LOCK_NAME,
    SequenceBusyError,
    check_wait,
    output_lock,
    sequence_lock,
)

from tests.conftest import abandoned_write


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


# A process that takes the lock of argv[1] as "holder", says so, and keeps it until killed; with
# argv[2] == "fork" it starts a child that inherits the lock's descriptor, names the child, and
# exits itself while the child keeps the lock (a stray worker of a killed run).
HOLDER = """
import os, sys, time
from horizon_bench.core.locking import sequence_lock
with sequence_lock(sys.argv[1], what="holder"):
    if sys.argv[2] == "fork":
        child = os.fork()
        if child == 0:
            time.sleep(120)
            os._exit(0)
        print(child, flush=True)
        os._exit(0)
    print(os.getpid(), flush=True)
    time.sleep(120)
"""


@pytest.fixture
def held(tmp_path):
    """Start a process holding ``tmp_path``'s lock (``held(mode)`` -> the pid that holds it); every
    holder is killed at the end."""
    started: list[int] = []

    def start(mode: str) -> tuple[int, subprocess.Popen]:
        proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path), mode], stdout=subprocess.PIPE, text=True)
        pid = int(proc.stdout.readline())
        started.append(pid)
        return pid, proc

    yield start
    for pid in started:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_a_bounded_wait_gives_up_after_its_seconds_naming_the_holder(tmp_path, held, capsys):
    pid, _ = held("hold")
    start = time.monotonic()
    with pytest.raises(SequenceBusyError) as err, sequence_lock(tmp_path, wait=0.6):
        pytest.fail("the lock was taken while another process holds it")
    waited = time.monotonic() - start
    assert 0.6 <= waited < 10
    assert str(err.value) == f"{tmp_path}: still in use by another run after waiting 0.6 s (pid {pid} holder)"
    assert f"waiting for another run to finish (pid {pid} holder) (at most 0.6 s)" in capsys.readouterr().err


def test_without_wait_a_held_lock_is_refused_at_once(tmp_path, held):
    pid, _ = held("hold")
    start = time.monotonic()
    with pytest.raises(SequenceBusyError, match=rf"in use by another run \(pid {pid} holder\); wait for it"):
        with sequence_lock(tmp_path):
            pass
    assert time.monotonic() - start < 2


def test_a_holder_that_exited_while_its_child_keeps_the_lock_is_named_with_the_childs_pid(tmp_path, held):
    child, parent = held("fork")
    parent.wait(30)  # the process the lock file names has exited
    with pytest.raises(SequenceBusyError) as err, sequence_lock(tmp_path):
        pass
    msg = str(err.value)
    assert f"(pid {parent.pid} holder, which has exited; process {child} it started still holds the lock:" in msg
    assert msg.endswith(f"stop that process to release it); {BUSY_ADVICE}")
    os.kill(child, signal.SIGKILL)  # not a child of ours (the holder's): init reaps it
    deadline = time.monotonic() + 10
    while True:  # the kernel drops the lock with its last holder
        try:
            with sequence_lock(tmp_path, what="after"):
                break
        except SequenceBusyError:
            assert time.monotonic() < deadline, "the lock outlived the process that held it"
            time.sleep(0.05)


def test_the_lock_is_reentrant_in_its_thread_and_held_until_the_outer_release(tmp_path):
    others: list[str] = []

    def other_thread() -> None:
        try:
            with sequence_lock(tmp_path, what="other"):
                others.append("took it")
        except SequenceBusyError:
            others.append("refused")

    with sequence_lock(tmp_path, what="outer"):
        with sequence_lock(tmp_path, what="inner"), sequence_lock(tmp_path, wait=True, what="inner"):
            assert (tmp_path / LOCK_NAME).read_text() == f"{os.getpid()} outer\n"  # the outer holder's name
        t = threading.Thread(target=other_thread)
        t.start()
        t.join()
        assert others == ["refused"]  # still held after the inner releases, also against our own threads
    assert (tmp_path / LOCK_NAME).read_text() == ""
    t = threading.Thread(target=other_thread)
    t.start()
    t.join()
    assert others == ["refused", "took it"]


@pytest.mark.parametrize("wait", [-1, -0.5, float("nan"), float("inf"), "soon", None])
def test_a_wait_that_is_not_a_finite_number_of_seconds_is_refused_in_one_line(tmp_path, wait):
    with pytest.raises(HorizonBenchError, match=r"^wait: ") as err:
        check_wait(wait)
    assert "\n" not in str(err.value)
    with pytest.raises(HorizonBenchError, match=r"^wait: "), sequence_lock(tmp_path, wait=wait):
        pass
    assert not (tmp_path / LOCK_NAME).exists()  # refused before any lock file is made


@pytest.mark.parametrize(("wait", "taken"), [(False, False), (True, True), (0, 0.0), (2.5, 2.5), ("3", 3.0)])
def test_a_wait_of_a_flag_or_seconds_is_taken(wait, taken):
    got = check_wait(wait)
    assert got == taken and type(got) is type(taken)
