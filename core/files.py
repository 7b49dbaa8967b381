"""Atomic file writes: a reader never sees half a file, and an interrupted write leaves the old one."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from horizon_bench.core.errors import HorizonBenchError

_UMASK_LOCK = threading.Lock()
TEMP_SUFFIX = ".tmp"
# What ``tempfile.mkstemp(prefix=".NAME.", suffix=TEMP_SUFFIX)`` makes: a hidden name, eight random characters.
_TEMP_NAME = re.compile(r"^\.(?P<target>.+)\.[a-z0-9_]{8}" + re.escape(TEMP_SUFFIX) + "$")


class FileWriteError(HorizonBenchError):
    """A file that cannot be written: an unwritable folder, a plain file where a folder belongs."""


def current_umask() -> int:
    """The process's umask (reading it means setting it, so other threads wait meanwhile)."""
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def temporary_beside(target: Path) -> tuple[int, str]:
    """An open, empty temporary file next to ``target`` (fd, path), named so that
    :func:`remove_interrupted_writes` recognises it if its writer is killed."""
    return tempfile.mkstemp(prefix=f".{target.name}.", suffix=TEMP_SUFFIX, dir=target.parent)


def remove_interrupted_writes(root: str | os.PathLike, skip_below: str | None = None) -> list[Path]:
    """Delete the temporaries that killed writers left under ``root``; return what was deleted.

    Only safe while nobody writes there, that is under the folder's lock. Folders holding a
    file named ``skip_below`` (a nested lock) belong to another lock and are left alone.
    """
    removed = []
    for folder, _dirs, names in _walk(Path(root), skip_below):
        for name in names:
            if _TEMP_NAME.match(name):
                path = Path(folder) / name
                path.unlink(missing_ok=True)
                removed.append(path)
    return removed


def remove_interrupted_writes_of(targets: Iterable[str | os.PathLike]) -> list[Path]:
    """Delete the temporaries that killed writers of ``targets`` left beside them; return what was
    deleted. For a folder shared with other writers: only safe under a lock that every writer of
    these targets takes (``core.locking.output_lock``)."""
    removed = []
    for target in map(Path, targets):
        if not target.parent.is_dir():
            continue
        for path in target.parent.iterdir():
            found = _TEMP_NAME.match(path.name)
            if found and found["target"] == target.name:
                path.unlink(missing_ok=True)
                removed.append(path)
    return removed


def require_folder_of(path: str | os.PathLike, option: str) -> Path:
    """``path`` (a file the user named with ``option``) as a Path, refused in one line unless the
    folder it goes into exists: a typo in a folder's name must not make new folders."""
    p = Path(path)
    folder = p.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise FileWriteError(f"{option} {p}: the folder {folder} {what}; make it first, or name another")
    return p


def require_output_folder(path: str | os.PathLike, option: str) -> Path:
    """``path`` (an output folder the user named with ``option``) as a Path, refused in one line
    when it, or the nearest part of it that exists, is not a folder (a plain file, say), so that a
    command refuses before its work rather than when it comes to write. A missing folder is fine:
    the writer makes it."""
    p = Path(path)
    for part in (p, *p.parents):
        if part.exists():
            if not part.is_dir():
                where = "" if part == p else f" ({part} is)"
                raise FileWriteError(f"{option} {p}: is a file, not a folder{where}; name a folder (made if missing)")
            break
    return p


def _link_out_of(top: Path, path: Path) -> Path | None:
    """Where ``path`` leads if it is a symbolic link whose target (followed to the end, existing
    or not) lies outside the resolved folder ``top``; else None."""
    if not path.is_symlink():
        return None
    dest = Path(os.path.realpath(path))  # unlike Path.resolve, no error on a loop of links
    return None if dest.is_relative_to(top) else dest


def refuse_links_out(
    root: str | os.PathLike, paths: Iterable[str | os.PathLike] | None = None, skip_below: str | None = None
) -> None:
    """Refuse (:class:`FileWriteError`, one line) a symbolic link under the folder ``root`` that
    leads out of it, since a write there would land outside: with ``paths`` None every link found
    walking ``root`` (folders holding ``skip_below`` left out, as in
    :func:`remove_interrupted_writes`), else the links on the way to each of ``paths`` (under
    ``root``) and the paths themselves. Links that stay inside ``root``, and hard links, are fine.
    """
    top = Path(root)
    real = Path(os.path.realpath(top))
    if paths is None:
        found: Iterable[Path] = (
            Path(folder) / name
            for folder, dirs, names in _walk(top, skip_below)
            for name in (*dirs, *names)  # os.walk lists a link to a folder among the folders
        )
    else:
        found = (
            p for target in map(Path, paths) for p in (target, *target.parents) if p != top and p.is_relative_to(top)
        )
    for p in found:
        dest = _link_out_of(real, p)
        if dest is not None:
            raise FileWriteError(
                f"{p}: is a symbolic link to {dest}, outside {top}; horizon-bench does not write through it:"
                " remove the link (or put a real folder or file there)"
            )


def _walk(top: Path, skip_below: str | None) -> Iterator[tuple[str, list[str], list[str]]]:
    """``os.walk(top)`` (links not followed), leaving out the folders below ``top`` that hold a
    file named ``skip_below`` (a nested lock: another writer's)."""
    for folder, dirs, names in os.walk(top):
        if skip_below is not None and Path(folder) != top and skip_below in names:
            dirs[:] = []
            continue
        yield folder, dirs, names


@contextlib.contextmanager
def replacing(target: str | os.PathLike) -> Iterator[str]:
    """A temporary path beside ``target`` for the ``with`` body to write; when the body ends it
    becomes ``target`` (one rename, so a reader never sees half a file), with the mode an
    ordinary ``open`` would give it (0666 less the umask), not the 0600 of ``mkstemp``. If the
    body fails, the temporary goes and ``target`` is as it was."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = temporary_beside(target)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through :func:`replacing`, synced to disk before the rename."""
    target = Path(path)
    try:
        with replacing(target) as tmp, open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        raise FileWriteError(f"{target}: cannot be written ({exc.strerror or exc})") from None
    return target


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def sha256_bytes(data: bytes) -> str:
    """The SHA-256 of ``data``, as 64 hex digits (the form frames.parquet's ``*_sha256`` columns hold)."""
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes, as 64 hex digits (:func:`sha256_bytes` of its content, read
    in blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
