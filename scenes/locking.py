"""One writer per folder: an advisory ``fcntl.flock`` on ``FOLDER/.lock``.

``generate``, ``detect``, ``score`` and the suite runner hold a sequence directory's for their
whole run, so two runs into one directory cannot interleave their writes; ``leaderboard`` and the
sweeps hold their output folder's while they write its files (and ``leaderboard`` the sweeps
folder's while it reads it). The kernel drops the lock when its holder dies (even by SIGKILL), so
a killed run never leaves a stale lock behind; the pid written into the file only names the
holder in a refusal or while another waits. Whoever takes the lock first deletes the temporaries
of writes a killed holder left half done.

No writer follows a link out of its folder: a lock file that is a symbolic link (or has another
name, a hard link) is refused rather than truncated, and so is a symbolic link under a sequence
directory, or on the way to an output folder's files, that leads outside
(``scenes.files.refuse_links_out``).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import stat
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

from horizon_bench.scenes.errors import HorizonBenchError
from horizon_bench.scenes.files import refuse_links_out, remove_interrupted_writes, remove_interrupted_writes_of

LOCK_NAME = ".lock"


class SequenceBusyError(HorizonBenchError):
    """Another process holds the lock of a sequence directory (or of another folder)."""


def _holder(path: Path) -> str:
    try:
        text = path.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return "unknown"
    return text or "unknown"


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


@contextlib.contextmanager
def _holding(r: Path, wait: bool, what: str, busy: str = "") -> Iterator[int]:
    """Hold the flock of ``r/.lock`` (``r`` created if missing). Without ``wait`` a held lock
    raises :class:`SequenceBusyError` (``busy``: its advice); with it, say on stderr whom this
    waits for, then block until they finish."""
    path = r / LOCK_NAME
    if r.exists() and not r.is_dir():
        raise HorizonBenchError(f"{r}: is a file, not a folder")
    try:
        r.mkdir(parents=True, exist_ok=True)
        fd, writable = _open_lock_file(path)
    except OSError as exc:
        raise HorizonBenchError(f"{r}: cannot be locked for writing ({exc.strerror or exc})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if not wait:
                raise SequenceBusyError(f"{r}: in use by another run (pid {_holder(path)}); {busy}") from None
            print(f"{r}: waiting for another run to finish (pid {_holder(path)})", file=sys.stderr, flush=True)
            fcntl.flock(fd, fcntl.LOCK_EX)
        if writable:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()} {what}\n".encode("ascii", "replace"))
        try:
            yield fd
        finally:
            # Empty the file before unlocking so a later reader names no finished process.
            if writable:
                with contextlib.suppress(OSError):
                    os.ftruncate(fd, 0)
    finally:
        os.close(fd)


@contextlib.contextmanager
def sequence_lock(root: str | Path, wait: bool = False, what: str = "horizon-bench") -> Iterator[Path]:
    """Hold the lock of the sequence directory ``root`` (created if missing) for the ``with`` body.

    Without ``wait`` a held lock raises :class:`SequenceBusyError` naming the holder's pid;
    with it, block until the holder finishes.
    """
    r = Path(root)
    with _holding(r, wait, what, "wait for it to finish, or pass --wait"):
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
    with _holding(r, True, what):
        refuse_links_out(r, paths)
        remove_interrupted_writes_of(paths)
        yield r
