"""``bench quality``: each renderer's noise against its own reference count, at a tiny size;
and the pixel sampler Mitsuba renders with keeps the sample count it is asked for."""

import json

import cv2
import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.scenes.errors import InvalidParameterError
from typer.testing import CliRunner

runner = CliRunner()


def test_bench_quality_measures_each_renderer_against_its_own_reference(tmp_path):
    pytest.importorskip("mitsuba")
    out = tmp_path / "quality.png"
    res = runner.invoke(app, ["bench", "quality", "--renderer", "blender,mitsuba", "--samples", "1,4",
                              "--resolution", "64x48", "--out", str(out), "--json"])  # fmt: skip
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    assert list(got["renderers"]) == ["blender", "mitsuba"] and got["samples"] == [1, 4]
    for name, r in got["renderers"].items():
        assert r["renderer"]["name"] == name
        assert r["rms_vs_reference"][-1] == 0.0 and r["ground_rms_vs_reference"][-1] == 0.0
        # One sample per pixel is visibly noisier than four, on the ground above all.
        assert r["ground_rms_vs_reference"][0] > r["rms_vs_reference"][0] > 0.002, (name, r)
        assert all(s > 0 for s in r["seconds"])
    assert got["renderers"]["mitsuba"]["sky_bake_s"] > 0 and "sky_bake_s" not in got["renderers"]["blender"]
    figure = cv2.imread(str(out))
    assert figure is not None and figure.shape[0] > figure.shape[1] / 4  # a row of crops per renderer


def test_bad_sample_counts_are_refused():
    res = runner.invoke(app, ["bench", "quality", "--samples", "4,0"])
    assert isinstance(res.exception, InvalidParameterError), res.output
    assert res.exception.field == "--samples" and "at least 1" in str(res.exception)


def test_mitsuba_renders_exactly_the_samples_asked_for():
    mi = pytest.importorskip("mitsuba")
    from horizon_bench.render.mitsuba import choose_variant

    choose_variant(quiet=True)
    from horizon_bench.render.mitsuba.scene import pixel_sampler

    kinds = {n: pixel_sampler(n)["type"] for n in range(1, 300)}
    assert [n for n, k in kinds.items() if k == "ldsampler"] == [4, 16, 64, 256]
    for n in range(1, 300):
        assert mi.load_dict(pixel_sampler(n)).sample_count() == n, (n, kinds[n])
