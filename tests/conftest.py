"""Shared fixtures: small sequences whose images come from the analytic truth (no renderer)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest
from horizon_bench.benchmark.synthetic import horizon_image
from horizon_bench.core.files import temporary_beside
from horizon_bench.core.images import write_png
from horizon_bench.core.tables import write_frames
from horizon_bench.scenes.attitude import Attitude
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import write_json
from horizon_bench.scenes.spec import load_spec, with_overrides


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
