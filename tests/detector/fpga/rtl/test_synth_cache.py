"""The synthesis cache (``results/hardware/``, shared by every sweep): an entry is written whole,
under the cache folder's lock, and reads back as it was."""

from __future__ import annotations

import fcntl
import json
import os

import pytest

pytest.importorskip("amaranth")

from horizon_bench.core.locking import LOCK_NAME
from horizon_bench.detector.fpga.rtl import synth


def test_an_entry_is_written_atomically_while_the_folder_is_locked(tmp_path, monkeypatch):
    cache = tmp_path / "hardware"
    seen = []
    write = synth.atomic_write_text

    def checking(path, text):
        # Another open file description's flock must be refused: the writer holds the folder's lock.
        fd = os.open(cache / LOCK_NAME, os.O_RDWR)
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(fd)
        seen.append(path)
        return write(path, text)

    monkeypatch.setattr(synth, "atomic_write_text", checking)
    result = {"key": "0123456789abcdef", "target": "xcup", "counts": {"LUT": 12, "FF": 3}, "seconds": 1.5}
    path = synth.store(cache, "xcup", result)
    assert seen == [path] and path == cache / "xcup-0123456789abcdef.json"
    assert json.loads(path.read_text()) == result
    assert sorted(p.name for p in cache.iterdir()) == [LOCK_NAME, path.name]  # no temporary left
    # Released after the write: another writer may take it at once.
    fd = os.open(cache / LOCK_NAME, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        os.close(fd)
