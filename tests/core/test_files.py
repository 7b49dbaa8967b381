"""Atomic writes and the clean-up of writes that a killed process left half done."""

import hashlib
import os
import stat

import pytest
from horizon_bench.core.files import (
    FileWriteError,
    atomic_write_bytes,
    remove_interrupted_writes,
    require_output_folder,
    sha256_bytes,
    sha256_file,
)
from horizon_bench.core.locking import LOCK_NAME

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


def test_the_checksum_of_bytes_and_of_a_file_is_sha256_in_hex(tmp_path):
    data = bytes(range(256)) * 5000  # over a megabyte: the file is read in more than one block
    (tmp_path / "f").write_bytes(data)
    want = hashlib.sha256(data).hexdigest()
    assert sha256_bytes(data) == want
    assert sha256_file(tmp_path / "f") == want
    assert sha256_bytes(b"") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"


def test_an_output_folder_that_exists_or_can_be_made_is_accepted(tmp_path):
    (tmp_path / "there").mkdir()
    assert require_output_folder(tmp_path / "there", "--out") == tmp_path / "there"
    assert require_output_folder(tmp_path / "a" / "b", "--out") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # checked, not made


@pytest.mark.parametrize("where", ["itself", "a parent"])
def test_an_output_folder_that_is_a_plain_file_is_refused_in_one_line(tmp_path, where):
    (tmp_path / "results").write_text("not a folder")
    out = tmp_path / "results" if where == "itself" else tmp_path / "results" / "sub"
    with pytest.raises(FileWriteError, match=r"^--out .*: is a file, not a folder") as err:
        require_output_folder(out, "--out")
    assert "\n" not in str(err.value) and str(out) in str(err.value)
