"""Issue #25: no writer follows a link out of its folder, no folder is made that the user did not
name, and a command refused for its options or its scheduler writes nothing."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest
from horizon_bench.benchmark.cli import run_cli
from horizon_bench.benchmark.publish import publish

ROOT = Path(__file__).resolve().parents[2]
CALIB = ROOT / "scenes/presets/cameras/basler-dart-60.yaml"
TINY = ["sea", "--frames", "2", "--resolution", "64x48"]
RENDER = [*TINY, "--renderer", "analytic", "--samples", "1"]


def tree(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (links not followed) and the SHA-256 of its bytes."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def cli(capsys, *args) -> tuple[int, str]:
    """Exit status and stderr of ``horizon-bench ARGS``, run here."""
    capsys.readouterr()
    code = run_cli([str(a) for a in args])
    return code, capsys.readouterr().err


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    """A tiny rendered sequence, detected and scored."""
    seq = tmp_path_factory.mktemp("writes") / "seq"
    for args in (["generate", *RENDER, "--out", seq], ["detect", seq, "--detector", "ahrs-only"], ["score", seq]):
        assert run_cli([str(a) for a in args]) == 0, args
    return seq


# What is made a link to a place outside the sequence, and the command that would write through it.
LINKS = {
    ".lock": "detect",  # truncated to write the holder's pid
    "images": "generate",  # a corrupt image is rendered again
    "masks": "generate",
    "logs": "generate",  # the renderer's log
    ".work": "generate",  # the job files
    "frames.journal.jsonl": "generate",  # appended to
    "detections": "detect",  # a corrupt table is computed again
    "scores": "score",
}


@pytest.mark.parametrize("name", LINKS)
def test_no_writer_follows_a_link_out_of_the_sequence(rendered, tmp_path, capsys, name):
    seq = shutil.copytree(rendered, tmp_path / "seq")
    outside = tmp_path / "outside"
    outside.mkdir()
    there = outside / name
    if (seq / name).is_dir():
        shutil.move(seq / name, there)
        first = next(p for p in sorted(there.rglob("*")) if p.is_file())
        first.write_bytes(b"not what the sequence recorded")  # so the command has to write it again
    elif name in (".lock", "frames.journal.jsonl"):
        (seq / name).unlink(missing_ok=True)
        there.write_bytes(b"someone else's file\n")
    else:
        there.mkdir()
        (there / "theirs.txt").write_bytes(b"someone else's file\n")
    if LINKS[name] == "generate" and name not in ("images", "masks"):
        next((seq / "images").rglob("*.png")).write_bytes(b"x")  # something to render
    (seq / name).symlink_to(there)
    before = tree(outside)
    args = {"generate": ["generate", *RENDER, "--out", seq], "detect": ["detect", seq, "--detector", "ahrs-only"]}
    code, err = cli(capsys, *args.get(LINKS[name], ["score", seq]))
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"error: {seq / name}: is a symbolic link"), err
    assert "remove" in err and "Traceback" not in err
    assert tree(outside) == before  # byte for byte
    assert (seq / name).is_symlink()  # refused, not repaired behind the user's back


def test_a_link_that_stays_inside_the_sequence_is_written_through(rendered, tmp_path, capsys):
    seq = shutil.copytree(rendered, tmp_path / "seq")
    shutil.move(seq / "detections", seq / "kept")
    (seq / "detections").symlink_to("kept", target_is_directory=True)
    (seq / "kept" / "ahrs-only.parquet").write_bytes(b"junk")
    assert cli(capsys, "detect", seq, "--detector", "ahrs-only")[0] == 0
    assert (seq / "kept" / "ahrs-only.parquet").read_bytes()[:4] == b"PAR1"


@pytest.mark.parametrize("name", [".lock", "figures"])
def test_an_output_folder_refuses_links_out_of_it(tmp_path, name):
    out, outside = tmp_path / "results", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    (outside / "a.png").write_bytes(b"theirs")
    if name == ".lock":
        (out / name).symlink_to(outside / "a.png")
    else:
        (out / name).symlink_to(outside, target_is_directory=True)
    with pytest.raises(Exception, match=f"^{out / name}: is a symbolic link") as got:
        publish(out, {"leaderboard.csv": b"x\n", "figures/a.png": b"ours"})
    assert "\n" not in str(got.value)
    assert tree(outside) == {"a.png": hashlib.sha256(b"theirs").hexdigest()}
    assert not (out / "leaderboard.csv").exists()


# Refused in one line before anything is written: the command, and how its refusal begins.
REFUSALS = {
    "horizon --mask": (
        ["horizon", "--calib", CALIB, "--yaw", 0, "--pitch", 0, "--roll", 0, "--mask", "new/dir/m.png"],
        "--mask new/dir/m.png: the folder new/dir does not exist",
    ),
    "show --out": (["show", "SEQ", "0", "--out", "new/s.png"], "--out new/s.png: the folder new does not exist"),
    "generate --labels-only --exr": (
        ["generate", *TINY, "--labels-only", "--exr", "--out", "new"],
        "--exr cannot be combined with --labels-only",
    ),
    "generate --scheduler": (
        ["generate", *RENDER, "--scheduler", "tcp://127.0.0.1:1", "--out", "new"],
        "--scheduler tcp://127.0.0.1:1: no Dask scheduler answers there",
    ),
}


@pytest.mark.parametrize("case", REFUSALS)
def test_a_refused_command_writes_nothing(rendered, tmp_path, capsys, monkeypatch, case):
    import dask
    import distributed  # noqa: F401  (its config defaults first: leaving dask.config.set below would
    # otherwise delete the whole "distributed" section that a first import inside it had loaded,
    # and a later LocalCluster in this worker process would fail with KeyError: 'distributed')

    monkeypatch.chdir(tmp_path)  # "new" is under tmp_path
    args, says = REFUSALS[case]
    before = tree(rendered)
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        code, err = cli(capsys, *(rendered if a == "SEQ" else a for a in args))
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"error: {says}"), err
    assert sorted(tmp_path.iterdir()) == []  # no folder, no lock file, no table
    assert tree(rendered) == before
