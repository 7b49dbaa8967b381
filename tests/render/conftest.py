"""Renders shared by the render tests: each configuration is rendered once per test run, by the
first process that asks for it (``tests.conftest.made_once``: pytest-xdist workers share it)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from horizon_bench.core.tables import write_frames
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.render.mitsuba.sky import sky_path
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import Sequence, read_sequence, write_json
from horizon_bench.scenes.spec import SequenceSpec

from tests.conftest import made_once

# Worlds without relief: (earth, k1, k2, altitude in m), by test id.
TRUTH_CASES = {
    "flat": ("flat", 0.0, 0.0, 300.0),
    "flat-distorted": ("flat", -0.3, 0.08, 300.0),
    "sphere-100m": ("spherical", 0.0, 0.0, 100.0),
    "sphere-1000m-distorted": ("spherical", -0.3, 0.08, 1000.0),
}
SKY_WIDTH = 256  # a coarse bake for Mitsuba: the masks do not depend on it, and it takes seconds


def truth_spec(earth: str, k1: float, k2: float, altitude: float) -> dict:
    """Two frames of a bank turn over a plain without relief, seen by two 128x96 cameras."""
    cams = [
        {"name": "cam0", "width": 128, "height": 96, "hfov_deg": 60.0, "k1": k1, "k2": k2, "mount": {"yaw_deg": -20.0}},
        # An off-centre principal point checks the render's lens shift.
        {
            "name": "cam1",
            "width": 128,
            "height": 96,
            "fx": 110.0,
            "fy": 110.0,
            "cx": 70.0,
            "cy": 41.0,
            "k1": k1,
            "k2": k2,
        },
    ]
    return {
        "name": "truth",
        "seed": 5,
        "frames": 2,
        "world": {"earth": earth},
        "terrain": {"kind": "plains", "relief_height_m": 0.0},
        "rig": {"cameras": cams},
        "flight": {"altitude_m": altitude, "segments": [{"kind": "turn", "duration_s": 10.0, "bank_deg": 20.0}]},
    }


def labelled(root: Path, spec: SequenceSpec, renderer: str) -> Path:
    """A sequence directory at ``root`` with the labels of ``spec`` and no images yet."""
    labels = make_labels(spec)
    root.mkdir(parents=True, exist_ok=True)
    write_frames(root / "frames.parquet", labels.frames)
    write_json(root / "sequence.json", sequence_meta(labels, {"name": renderer, "version": "test"}))
    return root


@pytest.fixture(scope="session")
def sky_bake(tmp_path_factory) -> Callable[[Path, SequenceSpec], Path]:
    """``sky_bake(root, spec)`` puts the baked sky of ``spec`` where Mitsuba looks for it in the
    sequence at ``root``, baked (with Blender, ``SKY_WIDTH`` wide) once per key in a test run:
    sequences of one sky share a bake (``render.mitsuba.sky.sky_path``)."""

    def bake(root: Path, spec: SequenceSpec) -> Path:
        target = sky_path(root, spec)

        def make(folder: Path) -> None:
            spec_file = folder / "spec.json"
            spec_file.write_text(json.dumps(spec.resolved()))
            envmap = [sys.executable, "-m", "horizon_bench.render.blender.envmap"]
            subprocess.run([*envmap, str(spec_file), str(folder / target.name), str(SKY_WIDTH)], check=True,
                           capture_output=True)  # fmt: skip

        baked = made_once(tmp_path_factory, target.stem, make) / target.name
        target.parent.mkdir(parents=True, exist_ok=True)
        return Path(shutil.copyfile(baked, target))

    return bake


@pytest.fixture(scope="session")
def render_once(tmp_path_factory, sky_bake) -> Callable[[str, SequenceSpec, str, int], Sequence]:
    """``render_once(key, spec, renderer, samples)``: the sequence of ``spec`` rendered by
    ``renderer`` at ``samples`` per pixel, rendered the first time ``key`` is asked for in a test
    run and the same directory after. Callers only read it."""

    def render(key: str, spec: SequenceSpec, renderer: str, samples: int) -> Sequence:
        what = json.dumps({"spec": spec.model_dump(mode="json"), "renderer": renderer, "samples": samples})

        def make(folder: Path) -> None:
            root = labelled(folder / "seq", spec, renderer)
            if renderer == "mitsuba":
                sky_bake(root, spec)
            render_pending(root, RenderJob(renderer=renderer, quality={"samples": samples}))
            (folder / "what.json").write_text(what)

        folder = made_once(tmp_path_factory, key, make)
        assert (folder / "what.json").read_text() == what, f"render_once({key!r}) asked for two different renders"
        return read_sequence(folder / "seq")

    return render
