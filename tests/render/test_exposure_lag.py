"""The auto-exposure's lag across frames: the EV follows the meter as 1 - exp(-t / tau), and the
images are the same whatever the chunking, the workers, or a kill and resume (analytic renderer,
64x48)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w
from horizon_bench.benchmark.cli import app
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.images import LUMA
from horizon_bench.core.journal import read_journal
from horizon_bench.render.analytic import AnalyticRenderer
from horizon_bench.render.base import Pose
from horizon_bench.render.chunk import STAGED_DIR
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.render.exposure import auto_ev, lagged_ev
from horizon_bench.render.protocol import Job, RecordReader
from horizon_bench.render.sensor import vignetting
from horizon_bench.render.settings import SETTINGS_KEY, check_resume
from horizon_bench.render.worker import render_chunk
from horizon_bench.scenes.attitude import world_from_body
from horizon_bench.scenes.sequence import read_sequence
from horizon_bench.scenes.spec import SpecError, load_spec, parse_spec
from typer.testing import CliRunner

from tests.conftest import clean_sensor, made_once

ROOT = Path(__file__).resolve().parents[2]
TAU_S = 0.3
# Six frames at 8 Hz: level, then a pull-up to the zenith (a step in what the meter sees at frame 3).
SIZE = ["--frames", "6", "--resolution", "64x48", "--renderer", "analytic"]
runner = CliRunner()


def _spec_file(folder: Path) -> Path:
    data = load_spec("paper-plains").model_dump(mode="json", exclude_none=True)
    data["rig"]["sensor"].update(exposure="auto", exposure_lag_s=TAU_S, response="srgb")
    pull_up = [{"kind": "straight", "duration_s": 0.25}, {"kind": "climb", "duration_s": 5.0, "climb_mps": 25.0}]
    data["flight"].update(transition_s=0.1, segments=pull_up)
    path = folder / "lagged.toml"
    path.write_bytes(tomli_w.dumps(data).encode())
    return path


def _generate(spec: Path, out: Path, *extra: str) -> None:
    res = runner.invoke(app, ["generate", str(spec), *SIZE, "--out", str(out), *extra])
    assert res.exit_code == 0, res.output


def _digest(seq: Path) -> dict[str, str]:
    files = [seq / "frames.parquet", *sorted((seq / "images").rglob("*.png")), *sorted((seq / "masks").rglob("*.png"))]
    return {p.relative_to(seq).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


@pytest.fixture(scope="session")
def made(tmp_path_factory) -> Path:
    """The spec file, its labels alone (``labels``), and the lagged sequence rendered from them in
    one chunk by one worker (``whole``): what every other way of rendering it must equal."""

    def make(folder: Path) -> None:
        _generate(_spec_file(folder), folder / "labels", "--labels-only")
        _generate(folder / "lagged.toml", shutil.copytree(folder / "labels", folder / "whole"))

    return made_once(tmp_path_factory, "lag", make)


@pytest.fixture
def whole(made: Path) -> Path:
    return made / "whole"


def test_a_step_is_followed_as_one_minus_exp_of_t_over_tau():
    s = clean_sensor(exposure="auto", exposure_lag_s=0.5)
    ev, dt = lagged_ev(None, -3.0, 0.0, s), 0.04
    assert ev == -3.0  # the first frame: its own meter
    for n in range(1, 60):
        ev = lagged_ev(ev, 1.0, dt, s)  # the scene 4 EV darker from frame 1 on
        assert ev == pytest.approx(1.0 - 4.0 * math.exp(-n * dt / 0.5), abs=1e-12)
    # Uneven steps compose: two of dt equal one of 2 dt.
    assert lagged_ev(lagged_ev(0.0, 2.0, 0.1, s), 2.0, 0.1, s) == pytest.approx(lagged_ev(0.0, 2.0, 0.2, s), abs=1e-12)
    limited = clean_sensor(exposure="auto", exposure_lag_s=0.5, auto_min_ev=-1.0, auto_max_ev=1.0)
    assert lagged_ev(None, 5.0, 0.0, limited) == 1.0
    with pytest.raises(SpecError, match="exposure_lag_s"):
        parse_spec(
            {
                "rig": {
                    "cameras": [{"name": "c", "hfov_deg": 60.0}],
                    "sensor": {"exposure": "fixed", "exposure_lag_s": 1.0},
                }
            }
        )


def _meters(seq_root: Path) -> dict[tuple[int, str], float]:
    """Each frame's own metered EV, from the analytic renderer's light in this process."""
    seq = read_sequence(seq_root)
    spec = parse_spec(seq.meta["spec"])
    renderer = AnalyticRenderer(spec)
    out = {}
    for row in seq.frames.itertuples(index=False):
        cam = seq.calibration(row.camera).camera
        r_wb = world_from_body(*(math.radians(v) for v in (row.yaw_deg, row.pitch_deg, row.roll_deg)))
        pose = Pose(row.frame, row.camera, np.array([row.north_m, row.east_m, -row.altitude_m]), r_wb,
                    seq.true_mount(row.camera))  # fmt: skip
        light = renderer.render(pose, renderer.view(cam)).rgb @ LUMA
        out[(int(row.frame), str(row.camera))] = auto_ev(light * vignetting(cam, spec.rig.sensor.vignetting),
                                                         spec.rig.sensor)  # fmt: skip
    return out


def test_the_recorded_exposure_follows_each_frames_meter_with_the_lag(whole):
    f = pd.read_parquet(whole / "frames.parquet")
    meters = _meters(whole)
    for camera, rows in f.groupby("camera"):
        rows = rows.sort_values("frame")
        t, got = rows.t_s.to_numpy(), rows.exposure_ev.to_numpy()
        m = np.array([meters[(int(k), camera)] for k in rows.frame])
        want = [m[0]]
        for i in range(1, len(m)):  # the formula, written out
            a = 1.0 - math.exp(-(t[i] - t[i - 1]) / TAU_S)
            want.append(want[-1] + a * (m[i] - want[-1]))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        # The pull-up at frame 3 is a step the meter sees at once and the exposure follows slowly.
        step = abs(m[3] - m[2])
        assert step > 0.1 and abs(got[3] - m[3]) > 0.5 * step
        left = (got[3:] - m[-1]) / (got[2] - m[-1])  # what is left of the step, against exp(-t / tau)
        np.testing.assert_allclose(left, np.exp(-(t[3:] - t[2]) / TAU_S), atol=0.03)
    assert not (whole / ".work").exists()  # every staged item developed and its file gone


def test_staged_items_of_a_killed_run_are_developed_not_rendered_and_equal_a_whole_run(made, whole, tmp_path):
    """The state a parent killed before it developed what its worker staged: the next run develops
    those staged items (frame 0 at once, frame 4 after the frames before it) and renders the rest."""
    seq = shutil.copytree(made / "labels", tmp_path / "seq")
    staged = [(0, "cam0"), (0, "cam1"), (4, "cam0")]
    # What a worker does with these items (here, in this process), its records never journalled.
    render_chunk(Job("analytic", str(seq), staged), tmp_path / "records.jsonl")
    rows = RecordReader(tmp_path / "records.jsonl").read_new()
    assert [(r.frame, r.camera) for r in rows] == staged and all(r.linear and r.image is None for r in rows)
    (seq / STAGED_DIR / "cam1" / "000005.npz").write_bytes(b"left by a run killed before it removed it")
    # Staged items count as rendered: a resume with other render settings is refused, as with images.
    meta = json.loads((whole / "sequence.json").read_text())
    frames = pd.read_parquet(seq / "frames.parquet")
    other = {**meta[SETTINGS_KEY], "samples": meta[SETTINGS_KEY]["samples"] + 1}
    with pytest.raises(HorizonBenchError, match="resume with the same settings"):
        check_resume(seq, meta, frames, other)
    assert check_resume(tmp_path / "none", meta, frames, other)  # no image and nothing staged: it may
    made = []
    render_pending(seq, RenderJob("analytic"), progress=made.append)
    assert sum(made) == 12 and _digest(seq) == _digest(whole)
    assert not (seq / ".work").exists()


@pytest.mark.slow
def test_one_chunk_equals_two_chunks_on_two_dask_workers(made, whole, tmp_path):
    seq = shutil.copytree(made / "labels", tmp_path / "two")
    render_pending(seq, RenderJob("analytic", workers=2, chunk_frames=3))
    assert _digest(seq) == _digest(whole)


@pytest.mark.slow
def test_killed_mid_run_then_resumed_equals_an_uninterrupted_run(made, whole, tmp_path):
    out = shutil.copytree(made / "labels", tmp_path / "killed")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # Two frames a worker: the workers' starts leave time for the kill to land mid-run.
    cmd = [sys.executable, "-m", "horizon_bench.benchmark.cli", "generate", str(made / "lagged.toml"), *SIZE,
           "--chunk-frames", "2", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=env)
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline and len(read_journal(out)) < 2:
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    got = len(read_journal(out))
    assert 2 <= got < 12  # some items journalled, not all
    render_pending(out, RenderJob("analytic"))
    assert _digest(out) == _digest(whole)
