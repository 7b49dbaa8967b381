"""Atomic writes and the clean-up of writes that a killed process left half done."""

import os
import stat

from horizon_bench.scenes.files import atomic_write_bytes, remove_interrupted_writes, temporary_beside
from horizon_bench.scenes.locking import LOCK_NAME, sequence_lock


def _abandoned(target):
    """A temporary as a writer killed between ``mkstemp`` and ``os.replace`` leaves it."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = temporary_beside(target)
    os.write(fd, b"half")
    os.close(fd)
    return tmp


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
    gone = {_abandoned(tmp_path / "a.parquet"), _abandoned(tmp_path / "detections" / "g.json")}
    removed = remove_interrupted_writes(tmp_path)
    assert {str(p) for p in removed} == gone
    assert all(p.exists() for p in keep)
    assert not any(os.path.exists(p) for p in gone)


def test_a_folder_under_its_own_lock_is_left_alone(tmp_path):
    (tmp_path / "inner").mkdir()
    (tmp_path / "inner" / LOCK_NAME).write_bytes(b"")
    theirs = _abandoned(tmp_path / "inner" / "deeper" / "frames.parquet")
    ours = _abandoned(tmp_path / "sequence.json")
    assert [str(p) for p in remove_interrupted_writes(tmp_path, skip_below=LOCK_NAME)] == [ours]
    assert os.path.exists(theirs)


def test_taking_the_lock_removes_what_a_killed_holder_left(tmp_path):
    left = _abandoned(tmp_path / "detections" / "gradient-sampling.json")
    with sequence_lock(tmp_path):
        assert not os.path.exists(left)
        assert sorted(p.name for p in (tmp_path / "detections").iterdir()) == []
