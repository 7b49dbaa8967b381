"""One writer per sequence directory: an advisory ``fcntl.flock`` on ``SEQ/.lock``.

``generate``, ``detect``, ``score`` and the suite runner hold it for their whole run, so two
runs into one directory cannot interleave their writes; ``leaderboard`` and the sweeps hold
their output folder's while they write its files. The kernel drops the lock when its
holder dies (even by SIGKILL), so a killed run never leaves a stale lock behind; the pid written
into the file only names the holder in the refusal. Whoever takes the lock first deletes the
temporaries of writes a killed holder left half done.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from horizon_bench.scenes.errors import HorizonBenchError
from horizon_bench.scenes.files import remove_interrupted_writes, remove_interrupted_writes_of

LOCK_NAME = ".lock"


class SequenceBusyError(HorizonBenchError):
    """Another process holds the sequence directory's lock."""


def _holder(path: Path) -> str:
    try:
        text = path.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return "unknown"
    return text or "unknown"


@contextlib.contextmanager
def _holding(r: Path, wait: bool, what: str, busy: str) -> Iterator[int]:
    """Hold the flock of ``r/.lock`` (``r`` created if missing); ``busy``: the refusal's advice."""
    if r.exists() and not r.is_dir():
        raise HorizonBenchError(f"{r}: is a file, not a folder")
    try:
        r.mkdir(parents=True, exist_ok=True)
        fd = os.open(r / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise HorizonBenchError(f"{r}: cannot be locked for writing ({exc.strerror or exc})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            raise SequenceBusyError(f"{r}: in use by another run (pid {_holder(r / LOCK_NAME)}); {busy}") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {what}\n".encode("ascii", "replace"))
        try:
            yield fd
        finally:
            # Empty the file before unlocking so a later reader names no finished process.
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
    with _holding(r, True, what, "it will finish shortly"):
        remove_interrupted_writes_of(r / t for t in targets)
        yield r
