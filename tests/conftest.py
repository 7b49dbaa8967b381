"""Shared fixtures: small sequences whose images come from the analytic truth (no renderer); one
folder made once for all the processes of a test run (``made_once``), among them one tiny Blender
generation (``blender_whole``) that several files compare their runs with; the slow tests first."""

from __future__ import annotations

import fcntl
import logging
import math
import os
import shutil
import subprocess
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from horizon_bench.benchmark.cli import run_cli
from horizon_bench.core.files import temporary_beside
from horizon_bench.core.images import write_png
from horizon_bench.core.tables import write_frames
from horizon_bench.scenes.attitude import Attitude
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import write_json
from horizon_bench.scenes.spec import CLEAN_LOOK, SensorSpec, load_spec, with_overrides
from horizon_bench.scenes.synthetic import horizon_image

ROOT = Path(__file__).resolve().parents[1]
# One tiny Blender generation in one chunk, so one Blender worker (its start costs more than the 8
# tiny renders: 4 frames x 2 cameras). Runs of it killed, resumed, split over workers or over a
# cluster must equal ``blender_whole``, byte for byte.
BLENDER_GENERATE = ["generate", "sea", "--frames", "4", "--resolution", "64x48", "--samples", "1",
                    "--chunk-frames", "4"]  # fmt: skip


def clean_sensor(**fields) -> SensorSpec:  # vignetting: SensorSpec's default, 0.2
    """A raw linear monochrome sensor at a fixed exposure (``scenes.spec.CLEAN_LOOK``) with
    ``fields`` changed: the tests of one camera stage start from it, not from the realistic default."""
    return SensorSpec(**{**CLEAN_LOOK["sensor"], **fields})


def pytest_configure(config) -> None:
    """Under pytest-xdist, on a fresh clone, compile the numba kernels in one background process
    (``tests.numba_warm``) while the workers start on the slow renders, which need no kernel,
    instead of in every worker at once."""
    if os.environ.get("PYTEST_XDIST_WORKER") or not getattr(config.option, "numprocesses", None):
        return
    if any((ROOT / "detector" / "fpga" / "__pycache__").glob("fast.*.nbi")):
        return  # compiled already (numba recompiles by itself what changed)
    config.numba_warm = subprocess.Popen([sys.executable, "-m", "tests.numba_warm"], cwd=ROOT,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip


def pytest_unconfigure(config) -> None:
    warm = getattr(config, "numba_warm", None)
    if warm is not None and warm.poll() is None:
        warm.kill()
        warm.wait()


def pytest_collection_modifyitems(config, items) -> None:
    """Under pytest-xdist the tests marked slow go first, so that the quick ones fill the gaps at
    the end of the run instead of one long test running alone there (a stable sort: the order
    within each kind stays the collection's)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        items.sort(key=lambda item: item.get_closest_marker("slow") is None)


def made_once(tmp_path_factory, name: str, make: Callable[[Path], None]) -> Path:
    """The folder ``name`` shared by all the processes of this test run (each pytest-xdist worker
    has a session of its own), made by ``make(folder)`` in the first one that asks for it while
    the others wait on a file lock; made under another name and renamed, so it is whole or absent."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the run's folder, above the workers' own
    shared = base / "made-once"
    shared.mkdir(exist_ok=True)
    done = shared / name
    with open(shared / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not done.is_dir():
            partial = shared / f"{name}.partial"
            shutil.rmtree(partial, ignore_errors=True)
            partial.mkdir()
            make(partial)
            partial.rename(done)
    return done


def abandoned_write(target: Path) -> str:
    """A temporary as a writer of ``target`` killed between ``mkstemp`` and ``os.replace`` leaves it."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = temporary_beside(target)
    os.write(fd, b"half")
    os.close(fd)
    return tmp


def write_analytic_sequence(out: Path, preset: str = "paper-plains", frames: int = 6, resolution=(640, 480)) -> Path:
    """A sequence directory with analytic images and exact labels."""
    spec = with_overrides(load_spec(preset), frames=frames, resolution=resolution)
    labels = make_labels(spec)
    f = labels.frames.copy()
    paths = []
    for row in f.itertuples():
        img = horizon_image(
            labels.rig[row.camera].camera,
            Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg),
            labels.true_mounts[row.camera],
            dip_rad=math.radians(row.dip_deg),
            seed=row.frame,
        )
        rel = f"images/{row.camera}/{row.frame:06d}.png"
        write_png(out / rel, img)
        paths.append(rel)
    f["image"] = paths
    f["image"] = f["image"].astype("string")
    write_frames(out / "frames.parquet", f)
    write_json(out / "sequence.json", sequence_meta(labels, {"name": "analytic-test-images", "version": "0"}))
    return out


@pytest.fixture(scope="session")
def analytic_sequence(tmp_path_factory) -> Path:
    return write_analytic_sequence(tmp_path_factory.mktemp("seq") / "paper-plains-small")


@pytest.fixture(scope="session")
def blender_whole(tmp_path_factory) -> Path:
    """An uninterrupted ``BLENDER_GENERATE`` by the command line in a process of its own, made once
    for all the test run's processes (a Blender generation costs about 9 s of CPU, nearly all of
    it the worker's start): read it, or copy it to change it."""

    def make(folder: Path) -> None:
        cmd = [sys.executable, "-m", "horizon_bench.benchmark.cli", *BLENDER_GENERATE, "--out", str(folder / "whole")]
        env = {k: v for k, v in os.environ.items() if k != "HORIZON_BENCH_SCHEDULER"}  # here, not on a cluster
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr

    return made_once(tmp_path_factory, "blender-whole", make) / "whole"


@dataclass(frozen=True)
class Ran:
    """What a test reads of a command's run: its exit status and what it wrote to stderr."""

    returncode: int
    stderr: str


@pytest.fixture
def here(capsys, caplog) -> Callable[..., Ran]:
    """``here(*args)``: ``horizon-bench ARGS`` run in this process (as tests/benchmark/test_writes.py
    runs it), for the refusals of bad input, which are about messages, not processes: a process of
    its own costs a second of CPU. Its stderr gets, after what the command wrote there, what a
    process of its own would also print there: the warnings Python shows by default and the log
    records of level WARNING and above (pytest captures both here)."""

    def run(*args: str | Path) -> Ran:
        capsys.readouterr()
        caplog.clear()
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("default")
            code = run_cli([str(a) for a in args])
        err = capsys.readouterr().err
        err += "".join(warnings.formatwarning(w.message, w.category, w.filename, w.lineno) for w in seen
                       if not issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning)))  # fmt: skip
        err += "".join(f"{r.getMessage()}\n" for r in caplog.records if r.levelno >= logging.WARNING)
        return Ran(code, err)

    return run
