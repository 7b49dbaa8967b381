"""Shared fixtures: small sequences whose images come from the analytic truth (no renderer); one
folder made once for all the processes of a test run (``made_once``); the slow tests first."""

from __future__ import annotations

import fcntl
import math
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from horizon_bench.core.files import temporary_beside
from horizon_bench.core.images import write_png
from horizon_bench.core.tables import write_frames
from horizon_bench.scenes.attitude import Attitude
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import write_json
from horizon_bench.scenes.spec import CLEAN_LOOK, SensorSpec, load_spec, with_overrides
from horizon_bench.scenes.synthetic import horizon_image

ROOT = Path(__file__).resolve().parents[1]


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
