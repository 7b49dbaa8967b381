"""One writer per folder: an advisory ``fcntl.flock`` on ``FOLDER/.lock``.

``generate``, ``detect``, ``score`` and the suite runner hold a sequence directory's for their
whole run, so two runs into one directory cannot interleave their writes; ``leaderboard`` and the
sweeps hold their output folder's while they write its files (and ``leaderboard`` the sweeps
folder's while it reads it). The kernel drops the lock when its holder dies (even by SIGKILL), so
a killed run never leaves a stale lock behind; the pid written into the file only names the
holder in a refusal or while another waits. Whoever takes the lock first deletes the temporaries
of writes a killed holder left half done.

``wait`` is False (refuse a held lock), True (wait as long as it takes) or a number of seconds
(then refuse). A lock whose recorded holder has exited while another process it started still
holds the descriptor (a stray worker) is named as such in the refusal, with that process's pid.
The lock is reentrant within a thread: a library function that takes it (``run_on_sequence``,
``score_sequence``, the sweeps) may be called by one that already holds it (a suite run); another
thread of the same process waits for it (or is refused) as another process would.

No writer follows a link out of its folder: a lock file that is a symbolic link (or has another
name, a hard link) is refused rather than truncated, and so is a symbolic link under a sequence
directory, or on the way to an output folder's files, that leads outside
(``core.files.refuse_links_out``).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import stat
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import refuse_links_out, remove_interrupted_writes, remove_interrupted_writes_of

LOCK_NAME = ".lock"
WAIT_POLL_S = 0.2  # how often a bounded wait looks at the lock again
BUSY_ADVICE = "wait for it to finish, or pass --wait (--wait-timeout SECONDS bounds the wait)"

# The folders this process holds, by thread and resolved path, with how deep the holding nests.
# Per thread: another thread of this process taking the lock waits or is refused like any other
# run (flock conflicts between two descriptors of one process), so threads never write at once.
_HELD: dict[tuple[int, Path], int] = {}
_HELD_GUARD = threading.Lock()


class SequenceBusyError(HorizonBenchError):
    """Another process holds the lock of a sequence directory (or of another folder)."""


def _holder(path: Path) -> str:
    """Who holds the lock, as its file names them, and whether that process is gone."""
    try:
        text = path.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return "pid unknown"
    if not text:
        return "pid unknown"
    pid = text.split()[0]
    if pid.isdigit() and not _alive(int(pid)):
        others = _lockers(path)
        if not others:  # /proc cannot tell (or the holder let go just now)
            return f"pid {text}, which has exited (a process it started may still hold the lock)"
        return (
            f"pid {text}, which has exited; process {', '.join(map(str, others))} it started still holds the lock:"
            " stop that process to release it"
        )
    return f"pid {text}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def _lockers(path: Path) -> list[int]:
    """The pids of the processes whose open descriptors hold a flock on ``path`` (empty where
    /proc cannot tell). Read from each process's ``/proc/PID/fdinfo``, not /proc/locks: that
    names the process that took the lock, which may have exited and left the descriptor to a
    child it started (a stray worker); a process waiting for the lock holds none."""
    try:
        st = path.stat()
    except OSError:
        return []
    found = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            fds = list((proc / "fd").iterdir())
        except OSError:  # gone, or another user's
            continue
        for fd in fds:
            try:
                here = os.stat(fd)
                if (here.st_dev, here.st_ino) != (st.st_dev, st.st_ino):
                    continue
                info = (proc / "fdinfo" / fd.name).read_text()
            except OSError:
                continue
            # "lock:\t1: FLOCK  ADVISORY  WRITE 1234 fe:00:5678 0 EOF" for a lock this descriptor holds
            if any(line.startswith("lock:") and "FLOCK" in line and "->" not in line for line in info.splitlines()):
                found.add(int(proc.name))
    return sorted(found)


def _open_lock_file(path: Path) -> tuple[int, bool]:
    """The lock file's descriptor, and whether the holder's pid can be written into it.

    O_NOFOLLOW: the pid is written by truncating the file, which through a link would empty its
    target; a link is refused (ELOOP), and so is a file with other names (a hard link) or a
    special file (a FIFO, a device), which cannot hold a pid. O_NONBLOCK: opening such a file
    must not wait for a peer."""
    try:
        try:
            fd, writable = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o666), True
        except PermissionError:
            if path.is_symlink() or not path.is_file():
                raise
            # Another user's lock file in a folder both may write: flock needs no write access.
            fd, writable = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK), False
    except OSError as exc:
        if exc.errno == errno.ELOOP or path.is_symlink():
            raise HorizonBenchError(f"{path}: is a symbolic link, not a lock file; remove it") from None
        raise
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise HorizonBenchError(f"{path}: is not a plain file (a FIFO or a device), so is not a lock file; remove it")
    if st.st_nlink > 1:
        os.close(fd)
        raise HorizonBenchError(f"{path}: has other names (a hard link), so is not this folder's lock file; remove it")
    return fd, writable


Wait = bool | float


def check_wait(wait: Wait) -> Wait:
    """``wait`` as :func:`sequence_lock` takes it; a negative or non-finite number of seconds is refused."""
    if isinstance(wait, bool):
        return wait
    try:
        seconds = float(wait)
    except (TypeError, ValueError):
        raise HorizonBenchError(f"wait: {wait!r} is not a number of seconds (nor True or False)") from None
    if not 0 <= seconds < float("inf"):
        raise HorizonBenchError(f"wait: {wait!r} must be a finite number of seconds >= 0 (or True or False)")
    return seconds


def _acquire(fd: int, r: Path, path: Path, wait: Wait, busy: str) -> None:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return
    except BlockingIOError:
        if wait is False:
            raise SequenceBusyError(f"{r}: in use by another run ({_holder(path)}); {busy}") from None
    limit = "" if wait is True else f" (at most {wait:g} s)"
    print(f"{r}: waiting for another run to finish ({_holder(path)}){limit}", file=sys.stderr, flush=True)
    if wait is True:
        fcntl.flock(fd, fcntl.LOCK_EX)
        return
    deadline = time.monotonic() + float(wait)
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            if time.monotonic() >= deadline:
                raise SequenceBusyError(
                    f"{r}: still in use by another run after waiting {wait:g} s ({_holder(path)})"
                ) from None
            time.sleep(WAIT_POLL_S)


@contextlib.contextmanager
def _holding(r: Path, wait: Wait, what: str, busy: str = "") -> Iterator[int | None]:
    """Hold the flock of ``r/.lock`` (``r`` created if missing). Without ``wait`` a held lock
    raises :class:`SequenceBusyError` (``busy``: its advice); with it, say on stderr whom this
    waits for, then block until they finish (or, for a number, until that many seconds passed).
    Yields None when this thread already holds it (reentrant)."""
    wait = check_wait(wait)
    key = (threading.get_ident(), r.resolve())
    with _HELD_GUARD:
        if _HELD.get(key):
            _HELD[key] += 1
            nested = True
        else:
            nested = False
    if nested:
        try:
            yield None
        finally:
            with _HELD_GUARD:
                _HELD[key] -= 1
        return
    path = r / LOCK_NAME
    if r.exists() and not r.is_dir():
        raise HorizonBenchError(f"{r}: is a file, not a folder")
    try:
        r.mkdir(parents=True, exist_ok=True)
        fd, writable = _open_lock_file(path)
    except OSError as exc:
        raise HorizonBenchError(f"{r}: cannot be locked for writing ({exc.strerror or exc})") from None
    try:
        _acquire(fd, r, path, wait, busy)
        if writable:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()} {what}\n".encode("ascii", "replace"))
        with _HELD_GUARD:
            _HELD[key] = 1
        try:
            yield fd
        finally:
            with _HELD_GUARD:
                _HELD.pop(key, None)
            # Empty the file before unlocking so a later reader names no finished process.
            if writable:
                with contextlib.suppress(OSError):
                    os.ftruncate(fd, 0)
    finally:
        os.close(fd)


@contextlib.contextmanager
def sequence_lock(root: str | Path, wait: Wait = False, what: str = "horizon-bench") -> Iterator[Path]:
    """Hold the lock of the sequence directory ``root`` (created if missing) for the ``with`` body.

    Without ``wait`` a held lock raises :class:`SequenceBusyError` naming the holder's pid;
    with ``True``, block until the holder finishes; with a number, wait at most that many
    seconds. Taken again by the thread that holds it, it does nothing more.
    """
    r = Path(root)
    with _holding(r, wait, what, BUSY_ADVICE) as fd:
        if fd is None:
            yield r
            return
        refuse_links_out(r, skip_below=LOCK_NAME)  # before anything here is touched
        # Holding the lock, no writer of ours is at work here: any temporary is a killed one's.
        remove_interrupted_writes(r, skip_below=LOCK_NAME)
        yield r


@contextlib.contextmanager
def output_lock(folder: str | Path, targets: Iterable[str | Path], what: str = "horizon-bench") -> Iterator[Path]:
    """Hold the lock of an output folder shared by several commands (``results/``, its sweeps)
    while the body writes ``targets`` (paths under ``folder``); waits for another holder, since
    what it guards is a few file writes. Other commands' files there, and their temporaries,
    are not touched: only the temporaries a killed writer of ``targets`` left are deleted."""
    r = Path(folder)
    paths = [r / t for t in targets]
    with _holding(r, True, what) as fd:
        if fd is None:
            yield r
            return
        refuse_links_out(r, paths)
        remove_interrupted_writes_of(paths)
        yield r
