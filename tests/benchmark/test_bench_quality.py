"""``bench quality``: each renderer's noise against its own reference count, at a tiny size;
bad ``--samples`` and ``--renderer`` lists are refused before anything renders."""

import json

import cv2
import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.core.errors import InvalidParameterError
from typer.testing import CliRunner

runner = CliRunner()


@pytest.mark.slow
def test_bench_quality_measures_each_renderer_against_its_own_reference(tmp_path):
    pytest.importorskip("mitsuba")
    out = tmp_path / "quality.png"
    # The sea: the quickest scene to build (no trees or buildings), and a ground with texture to be noisy.
    res = runner.invoke(app, ["bench", "quality", "--renderer", "blender,mitsuba", "--samples", "1,4", "--preset",
                              "sea", "--resolution", "64x48", "--out", str(out), "--json"])  # fmt: skip
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    assert list(got["renderers"]) == ["blender", "mitsuba"] and got["samples"] == [1, 4]
    for name, r in got["renderers"].items():
        assert r["renderer"]["name"] == name
        # One sample per pixel is visibly noisier than four, on the ground above all.
        assert r["ground_rms_vs_reference"][0] > r["rms_vs_reference"][0] > 0.002, (name, r)
        assert all(s > 0 for s in r["seconds"])
    assert got["renderers"]["mitsuba"]["sky_bake_s"] > 0 and "sky_bake_s" not in got["renderers"]["blender"]
    figure = cv2.imread(str(out))
    assert figure is not None and figure.shape[0] > figure.shape[1] / 4  # a row of crops per renderer


@pytest.mark.parametrize("samples", ["4,0", "", "4,,16", "-4", "1_000", "4,4,16", "4097", "²"])
def test_bad_sample_counts_are_refused(samples):
    res = runner.invoke(app, ["bench", "quality", "--samples", samples])
    assert isinstance(res.exception, InvalidParameterError), res.output
    assert res.exception.field == "--samples" and "from 1 to 4096" in str(res.exception)


@pytest.mark.parametrize("renderers", ["", ",", "blender,blender"])
def test_bad_renderer_lists_are_refused(renderers):
    for command in ("quality", "render"):
        res = runner.invoke(app, ["bench", command, "--renderer", renderers])
        assert isinstance(res.exception, InvalidParameterError), (command, res.output)
        assert res.exception.field == "--renderer"


@pytest.mark.parametrize("samples", ["", "0", "4,16", "blender=4", "blender=4,mitsuba=0", "blender=4,mitsuba=x",
                                     "blender=4,blender=2", "blender=4,mitsuba=2,cycles=1", "blender=4,mitsuba",
                                     "4,mitsuba=2", "blender=4,,mitsuba=2"])  # fmt: skip
def test_bench_render_refuses_bad_sample_counts(samples):
    res = runner.invoke(app, ["bench", "render", "--renderer", "blender,mitsuba", "--samples", samples])
    assert isinstance(res.exception, InvalidParameterError), res.output
    assert res.exception.field == "--samples" and "blender=4,mitsuba=2" in str(res.exception)


def test_bench_render_takes_one_count_or_one_per_renderer():
    from horizon_bench.benchmark.cli.samples import samples_per_renderer

    assert samples_per_renderer("4", ["blender", "mitsuba"]) == {"blender": 4, "mitsuba": 4}
    assert samples_per_renderer(" mitsuba=2, blender=4", ["blender", "mitsuba"]) == {"blender": 4, "mitsuba": 2}


def test_bench_render_with_workers_times_the_frames_past_each_workers_first(monkeypatch):
    # Two workers, 8 timed frames: chunks of 5 frames each. A start-up of 10 s and 3 s a frame per
    # worker: the short run (one frame each) ends at 13 s, the full one at 10 + 5 x 3 = 25 s; the
    # cluster renders 2 frames every 3 s, 1.5 s a frame.
    import contextlib

    import horizon_bench.benchmark.perf.render as perf
    from horizon_bench.scenes.spec import first_camera, load_spec, with_overrides

    runs = []

    def fake(spec, renderer, info, samples, workers, client=None):
        per_worker = -(-spec.frames // workers)
        runs.append(spec.frames)
        return [100.0 + 10.0 + 3.0 * per_worker] * spec.frames, 100.0, {}

    monkeypatch.setattr(perf, "_render_timed", fake)
    monkeypatch.setattr(perf, "open_client", lambda workers: contextlib.nullcontext("cluster"))
    spec = first_camera(with_overrides(load_spec("paper-plains"), frames=10))
    got = perf._time_one(spec, "mitsuba", {}, 8, 2, 2)
    assert runs == [2, 2, 10]  # a warm-up, the short run, the full run
    assert got["first_s"] == 13.0 and got["s_per_frame"] == 1.5
