"""A whole run on a tiny rendered suite: render, detect, score, sweep, leaderboard (Blender)."""

import json
import os
import re
from pathlib import Path

import pandas as pd
import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.suite import load_suite, make_sequence
from horizon_bench.benchmark.sweeps.common import pareto_front
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.dataset import RenderJob
from horizon_bench.scenes.spec import load_spec, with_overrides
from typer.testing import CliRunner

from tests.conftest import abandoned_write

SUITE = """
name = "tiny"
description = "a tiny suite for the tests"
[[sequences]]
preset = "sea"
frames = 2
resolution = "96x72"
samples = 1
[[detectors]]
detector = "ahrs-only"
[[detectors]]
detector = "gradient-sampling"
params = { shift_step_px = 2.0 }
[[detectors]]
detector = "gradient-sampling"
name = "gs-coarse"
params = { samples = 8 }
"""

SWEEP = """
name = "tiny-sweep"
ahrs = ["good"]
detector = "gradient-sampling"
[sequence]
preset = "sea"
frames = 2
resolution = "96x72"
samples = 1
[grid]
samples = [6, 12]
deg_step = [1.0]
"""

runner = CliRunner()


@pytest.mark.slow
def test_suite_run_sweep_and_leaderboard(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(SUITE)
    data, out = tmp_path / "data", tmp_path / "results"
    res = runner.invoke(app, ["run", str(suite), "--data", str(data)])
    assert res.exit_code == 0, res.output
    seq_dir = next((data / "sequences").iterdir())
    scores = json.loads((seq_dir / "scores" / "gradient-sampling.json").read_text())
    assert scores["frames"] == 4 and scores["params"]["shift_step_px"] == 2.0
    stamp = (seq_dir / "detections" / "gs-coarse.parquet").stat().st_mtime_ns
    images = {p: p.stat().st_mtime_ns for p in (seq_dir / "images").rglob("*.png")}
    again = runner.invoke(app, ["run", str(suite), "--data", str(data)])
    assert again.exit_code == 0, again.output
    assert (seq_dir / "detections" / "gs-coarse.parquet").stat().st_mtime_ns == stamp  # not recomputed
    assert {p: p.stat().st_mtime_ns for p in images} == images

    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
    killed_sweep = abandoned_write(out / "sweeps" / "tiny-sweep.csv")  # a sweep killed inside its write
    res = runner.invoke(app, ["sweep", str(sweep), "--data", str(data), "--out", str(out / "sweeps")])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "sweeps" / "tiny-sweep.csv")
    assert len(table) == 2 and set(table.samples) == {6, 12} and table.pareto.any()
    assert (out / "sweeps" / "tiny-sweep.png").read_bytes()[:4] == b"\x89PNG"
    assert not os.path.exists(killed_sweep)

    res = runner.invoke(app, ["leaderboard", str(suite), "--data", str(data), "--out", str(out)])
    assert res.exit_code == 0, res.output
    md = (out / "LEADERBOARD.md").read_text()
    assert "gs-coarse" in md and "seed 11" in md and "sha256" in md and "Sweeps" in md
    csv = pd.read_csv(out / "leaderboard.csv")
    assert set(csv.detector) == {"ahrs-only", "gradient-sampling", "gs-coarse"}
    html = (out / "leaderboard.html").read_text()
    assert html.count("data:image/png;base64,") >= 3  # self-contained
    before = (out / "leaderboard.csv").read_text()
    # What a leaderboard killed inside its writes leaves goes with the next one; another
    # command's temporary in the same folder stays.
    figure = next((out / "figures").glob("*-frame.png"))
    killed = [abandoned_write(out / "leaderboard.csv"), abandoned_write(figure)]
    theirs = abandoned_write(out / "notes.md")
    res = runner.invoke(app, ["leaderboard", str(suite), "--data", str(data), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "leaderboard.csv").read_text() == before  # the same results publish the same numbers
    assert not any(os.path.exists(p) for p in killed) and os.path.exists(theirs)


def test_bad_suites_are_refused(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[sequences]]\npreset = "nowhere"\n[[detectors]]\ndetector = "ahrs-only"\n')
    with pytest.raises(HorizonBenchError, match="nowhere"):
        load_suite(bad)
    bad.write_text('name = "x"\n[[sequences]]\npreset = "sea"\nframes = 0\n[[detectors]]\ndetector = "ahrs-only"\n')
    with pytest.raises(HorizonBenchError, match=r"sequences\.0\.frames = 0"):
        load_suite(bad)


@pytest.mark.parametrize(
    ("first", "second", "says"),
    [
        ('path = "a/seq"', 'path = "b/seq"',
         "sequences[0] (path a/seq) and sequences[1] (path b/seq) share the name 'seq'"),
        ('preset = "sea"\nframes = 2', 'preset = "sea"\nframes = 2',
         "sequences[0] (preset sea) and sequences[1] (preset sea) share the name 'sea-"),
    ],
    ids=["imported-folders", "same-sequence-twice"],
)  # fmt: skip
def test_a_suite_whose_sequences_share_a_folder_name_is_refused(tmp_path, first, second, says):
    """The results, the leaderboard's sections and its figures are keyed by the folder name."""
    suite = tmp_path / "twice.toml"
    suite.write_text(
        f'name = "x"\n[[sequences]]\n{first}\n[[sequences]]\n{second}\n[[detectors]]\ndetector = "ahrs-only"\n'
    )
    with pytest.raises(HorizonBenchError, match=re.escape(f"{suite}: {says}")) as exc:
        load_suite(suite)
    assert "\n" not in str(exc.value)
    res = runner.invoke(app, ["run", str(suite), "--data", str(tmp_path / "data")])
    assert res.exit_code == 1 and isinstance(res.exception, HorizonBenchError) and not (tmp_path / "data").exists()


def test_pareto_front():
    cost = pd.Series([1.0, 2.0, 3.0, 4.0]).to_numpy()
    err = pd.Series([5.0, 3.0, 4.0, 1.0]).to_numpy()
    assert pareto_front(cost, err).tolist() == [True, True, False, True]


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[2] / "results" / "suites").glob("*.toml")),
                         ids=lambda p: p.stem)  # fmt: skip
def test_every_committed_suite_is_valid(path):
    suite, sha = load_suite(path)
    assert suite.name == path.stem and suite.sequences and suite.detectors and len(sha) == 64


def test_make_sequence_writes_labels_then_renders_only_what_is_missing(tmp_path):
    spec = with_overrides(load_spec("sea"), frames=2, resolution=(48, 36))
    root, progress = tmp_path / "seq", []
    labels = make_sequence(root, spec, None, progress=lambda *a: progress.append(a))
    cameras = len(spec.rig.cameras)
    assert labels.made and labels.pending == labels.rendered == 0 and labels.renderer is None
    assert progress[-1] == (f"labels {root.name}", 2 * cameras, 2 * cameras)
    job = RenderJob("analytic", quality={"samples": 1})
    first = make_sequence(root, spec, job, progress=lambda *a: progress.append(a))
    assert not first.made and first.pending == first.rendered == 2 * cameras and first.renderer["name"] == "analytic"
    assert progress[-1] == (f"render {root.name}", 2 * cameras, 2 * cameras)
    assert first.seq.frames.image.notna().all()
    again = make_sequence(root, spec, job)
    assert (again.made, again.pending, again.rendered) == (False, 0, 0)
    gone = []
    fresh = make_sequence(root, spec, job, restart=True, removed=gone.append)
    assert fresh.made and fresh.rendered == 2 * cameras and "images" in gone[0] and "frames.parquet" in gone[0]
    with pytest.raises(HorizonBenchError, match="holds a different sequence"):
        make_sequence(root, with_overrides(spec, seed=3), job)
