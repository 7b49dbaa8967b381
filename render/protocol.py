"""The protocol between the dataset writer (parent) and a renderer's worker process.

The parent writes a job file (:class:`Job`, JSON) and names a results file; the worker appends
one JSON line per finished item (:class:`ItemRecord`), each flushed and fsynced before the next
item starts, so a killed worker leaves only whole records behind (a torn last line is ignored).
Both carry ``version``; a record of another version is refused. The worker's stdout and stderr
(the renderer's console chatter) go to a log file, never into this channel.

A worker never outlives its parent (:func:`worker_env` names the parent, :func:`die_with_parent`
and :func:`check_parent` in the worker act on it): the parent holds the sequence's lock, and a
worker writing on after it died would write into a sequence nobody holds, racing the next run.
The parent gives each worker a private temporary folder (``TMPDIR``, :func:`scratch_folder`).
The parent's death reaches the worker as SIGTERM, which a watchdog thread acts on even while the
main thread is inside a long renderer call (bpy releases the GIL while it renders): it lets an
item already being written finish (:func:`while_parent_lives`), kills the worker's own children,
removes the files the parent named for it (job, results, its ``TMPDIR``, and their folder if that
is then empty) and exits, so a killed run leaves no process and no file. A process's own
temporary folders elsewhere come from :func:`process_temp_folder`, which the next process clears
if this one is killed outright.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import json
import os
import select
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, NoReturn

from horizon_bench.core.errors import HorizonBenchError

VERSION = 2  # 2: a record carries the EV it was exposed at, or the staged file of an item not yet exposed
PARENT_ENV = "HORIZON_BENCH_PARENT_PID"  # the pid of the process a worker must not outlive
PR_SET_PDEATHSIG = 1  # linux/prctl.h
ORPHANED_EXIT = 75  # a worker that found its parent gone (nobody reads it: the parent is gone)
WATCH_S = 0.5  # how often the watchdog looks at the parent besides waking on SIGTERM (s)
LEAVE_WAIT_S = 10.0  # the longest an orphan waits for the item being written to finish (s)
REPARENT_WAIT_S = 1.0  # how long after SIGTERM the parent may still look alive (some kernels signal first)
_SOURCE_ROOT = str(Path(__file__).resolve().parents[1])  # the checkout holding horizon_bench's folders


def worker_env(tmpdir: str | os.PathLike | None = None) -> dict[str, str]:
    """The environment of a worker process this process starts: this checkout on ``PYTHONPATH``,
    this process's pid as the parent the worker dies with, and ``tmpdir`` (if given) as its
    ``TMPDIR``, a folder this process removes when the worker is done."""
    env = dict(os.environ)
    env["PYTHONPATH"] = _SOURCE_ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env[PARENT_ENV] = str(os.getpid())
    if tmpdir is not None:
        env["TMPDIR"] = str(tmpdir)
    return env


def scratch_folder(job_path: str | os.PathLike) -> Path:
    """The private ``TMPDIR`` of the worker of the job file ``job_path``: beside it, named for it
    (the parent makes and removes it; an orphaned worker removes it itself)."""
    return Path(job_path).with_suffix(".tmpdir")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # another user's process
    return True


_OWN_TEMP: dict[tuple[str, int], Path] = {}


def process_temp_folder(name: str) -> Path:
    """A folder of this process's own in the temporary folder, ``TMP/NAME-UID/PID/``, made on
    first use and removed at exit. The folders of processes that died without removing theirs
    (killed by SIGKILL) are removed first, so that what killed processes leave does not pile up."""
    key = (name, os.getpid())
    if key not in _OWN_TEMP:
        uid = os.getuid() if hasattr(os, "getuid") else 0
        base = Path(tempfile.gettempdir()) / f"{name}-{uid}"
        base.mkdir(mode=0o700, exist_ok=True)
        for old in base.iterdir():
            if old.name.isdigit() and not _alive(int(old.name)):
                shutil.rmtree(old, ignore_errors=True)
        own = base / str(os.getpid())
        own.mkdir(exist_ok=True)
        atexit.register(shutil.rmtree, own, ignore_errors=True)
        _OWN_TEMP[key] = own
    return _OWN_TEMP[key]


def _parent() -> int | None:
    value = os.environ.get(PARENT_ENV, "")
    return int(value) if value.isdigit() else None


def parent_alive() -> bool:
    """False once the process that started this one (by :func:`worker_env`) has died: this one
    was then handed to another parent (init or a subreaper). True when no parent is named."""
    parent = _parent()
    return parent is None or os.getppid() == parent


_writing = threading.Lock()  # held while an item is written (while_parent_lives)
_leaving = threading.Lock()  # taken once, by whoever makes this orphan leave
_leave: list[Path] = []  # what the parent named for this worker (die_with_parent)


def _children() -> list[int]:
    """The pids of this process's children (Linux: from /proc; elsewhere none are known)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, IndexError, ValueError):
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == os.getpid():  # after "pid (comm)": state, ppid
                pids.append(int(stat.parent.name))
    return pids


def _orphaned() -> NoReturn:
    """Leave as an orphan: children killed first (they write into what goes next), the files the
    parent named for this process and its own temporary folders removed, then exit at once."""
    _leaving.acquire()  # a second caller waits here for the first one's exit
    _remove_own()
    os._exit(ORPHANED_EXIT)


def _remove_own() -> None:
    for pid in _children():
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    for path in (*_leave, *(p for (_, pid), p in _OWN_TEMP.items() if pid == os.getpid())):
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    for folder in {p.parent for p in _leave}:
        with contextlib.suppress(OSError):
            folder.rmdir()  # only if now empty: other workers' files may still be there


def leave(code: int) -> NoReturn:
    """Exit now with ``code`` (stdout and stderr flushed), or as an orphan (:func:`check_parent`)
    if the parent has gone. A worker ends by this, not by the interpreter's shutdown, during which
    the watchdog no longer runs (bpy's teardown is long enough for a parent to die in it)."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    _leaving.acquire()  # from here the watchdog leaves the exit to this
    if not parent_alive():
        _remove_own()
        os._exit(ORPHANED_EXIT)
    os._exit(code)


def check_parent() -> None:
    """Leave at once, writing nothing more, if the parent has died (call before every write)."""
    if not parent_alive():
        _orphaned()


@contextlib.contextmanager
def while_parent_lives() -> Iterator[None]:
    """Around one item's writes: they start only while the parent lives, and its death (the
    watchdog of :func:`die_with_parent`) waits until they are done, so none is left half-written."""
    with _writing:
        check_parent()
        yield


def _watch(wakeup: int) -> None:
    """The watchdog: on SIGTERM (the parent's death signal) or when the parent is seen gone, wait
    for the item being written and leave. It runs while the main thread is in a renderer's call."""
    while True:
        term = False
        if select.select([wakeup], [], [], WATCH_S)[0]:
            term = signal.SIGTERM in os.read(wakeup, 512)  # signal numbers: the parent's death, or another
        deadline = time.monotonic() + (REPARENT_WAIT_S if term else 0.0)
        while parent_alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        if term or not parent_alive():
            _writing.acquire(timeout=LEAVE_WAIT_S)  # the item in progress finishes; none starts
            check_parent()  # the parent seen gone: leave as an orphan
            # SIGTERM with the parent still looking alive: a kernel slow to hand this process on
            # (under load, longer than REPARENT_WAIT_S), or another sender; the parent itself stops a
            # worker with SIGKILL. Either way this worker is done, and what was named for it goes
            # (the parent, if alive, removes the same files and finds the worker failed).
            _leaving.acquire()
            _remove_own()
            os._exit(128 + signal.SIGTERM)  # as SIGTERM's default would


def _on_sigterm(signum: int, frame) -> None:
    """SIGTERM in the main thread: the watchdog, woken by it, decides (see :func:`_watch`)."""


def die_with_parent(leave: Iterable[str | os.PathLike] = ()) -> None:
    """Have this process leave when its parent dies, removing ``leave`` (the files and folders the
    parent named for it) and its own temporary folders: the kernel sends SIGTERM then (Linux
    ``PR_SET_PDEATHSIG``), and a watchdog thread also looks every :data:`WATCH_S` s. Call it from
    the main thread, first; it leaves at once if the parent has already gone."""
    if _parent() is None:
        return
    _leave[:] = [Path(p) for p in leave]
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    signal.signal(signal.SIGTERM, _on_sigterm)
    # The C-level handler writes the signal's number here even while the main thread is busy in
    # C code, where Python handlers wait for it to return (a 640x480 Cycles render: ~0.5 s).
    signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)
    threading.Thread(target=_watch, args=(read_end,), name="parent-watchdog", daemon=True).start()
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # no prctl: the watchdog still sees the parent gone within WATCH_S
    # The parent may have died before the death signal was set, and then nobody will send it.
    check_parent()


@dataclass(frozen=True)
class Job:
    """What one worker process renders: which renderer, which sequence, which items, how."""

    renderer: str
    seq: str
    items: list[tuple[int, str]]
    quality: dict[str, Any] = field(default_factory=dict)
    exr: bool = False
    threads: int = 0
    version: int = VERSION

    def write(self, path: Path) -> None:
        d = asdict(self)
        d["items"] = [{"frame": int(f), "camera": str(c)} for f, c in self.items]
        path.write_text(json.dumps(d), encoding="utf-8")

    @classmethod
    def read(cls, path: str | Path) -> Job:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
        if d.get("version") != VERSION:
            raise HorizonBenchError(f"{path}: job version {d.get('version')!r}, this worker reads {VERSION}")
        d["items"] = [(int(i["frame"]), str(i["camera"])) for i in d["items"]]
        return cls(**d)


@dataclass(frozen=True)
class ItemRecord:
    """One finished item: its files (relative to the sequence), their checksums, the EV it was
    exposed at and the truth measured on the picture (sky fraction of the renderer's mask,
    ``render.visibility``'s row). A staged item (an exposure with a lag, ``render.exposure_lag``)
    has no image yet: ``image``, ``image_sha256`` and ``exposure_ev`` are None, ``visibility`` is
    empty and ``linear`` names its staged light, which the dataset writer exposes in frame order."""

    frame: int
    camera: str
    image: str | None
    mask: str
    image_sha256: str | None
    mask_sha256: str
    sky_fraction: float
    visibility: dict[str, Any]
    exr: str | None = None
    exposure_ev: float | None = None
    linear: str | None = None
    version: int = VERSION

    def to_result(self) -> dict[str, Any]:
        """The flat row the frame table records (a staged item's: with ``linear``, without an image)."""
        keys = ("frame", "camera", "image", "mask", "image_sha256", "mask_sha256", "sky_fraction")
        out = {k: getattr(self, k) for k in keys if getattr(self, k) is not None}
        for k in ("exr", "exposure_ev", "linear"):
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        return {**out, **self.visibility}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ItemRecord:
        if d.get("version") != VERSION:
            raise HorizonBenchError(f"a worker record of version {d.get('version')!r}; this version reads {VERSION}")
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise HorizonBenchError(f"a worker record with unknown field(s) {', '.join(sorted(unknown))}")
        return cls(**d)


class RecordWriter:
    """Appends records to the results file, each one flushed and fsynced."""

    def __init__(self, path: str | Path) -> None:
        self._fh = open(path, "a", encoding="utf-8")  # held for the worker's life

    def write(self, record: ItemRecord) -> None:
        self._fh.write(json.dumps(asdict(record), allow_nan=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


class RecordReader:
    """Reads whole records from a results file as the worker appends them."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._pos = 0
        self._partial = ""

    def read_new(self) -> list[ItemRecord]:
        """Records completed since the last call (a line without its newline waits for the next)."""
        if not self.path.exists():
            return []
        with open(self.path, encoding="utf-8") as fh:
            fh.seek(self._pos)
            data = fh.read()
            self._pos = fh.tell()
        text = self._partial + data
        lines = text.split("\n")
        self._partial = lines.pop()
        return [ItemRecord.from_dict(json.loads(line)) for line in lines if line.strip()]
