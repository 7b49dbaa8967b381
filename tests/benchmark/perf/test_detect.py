"""``bench detect``: robust timed beside the paper's search in one run, the datapaths' operation
counts, and both detectors on a rendered sequence's images."""

import pytest
from horizon_bench.benchmark.cli import app
from horizon_bench.benchmark.perf.detect import detect_speed, rendered_speed
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.detector.fpga.rtl.table1 import PAPER_CAMERA
from horizon_bench.detector.gradient_sampling import GradientSamplingParams
from horizon_bench.detector.op_counts import gradient_sampling_ops, robust_ops
from horizon_bench.detector.robust import RobustParams
from horizon_bench.render.base import renderer_info
from horizon_bench.render.create import create_or_open
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.render.settings import render_settings
from horizon_bench.scenes.spec import first_camera, load_spec, with_overrides
from typer.testing import CliRunner

EARLIER_KEYS = ("machine", "frame", "params", "detect_ms", "detect_nodist_ms", "remap_ms", "ratio_distortion",
                "ratio_remap")  # fmt: skip


def test_robust_is_timed_beside_the_paper_search_with_both_operation_counts():
    r = detect_speed(5)
    assert set(EARLIER_KEYS) <= set(r) and r["frame"] == "1928x1208"
    assert r["robust_params"] == RobustParams().model_dump(mode="json")
    assert r["robust_ms"] > 0 and r["ratio_robust"] == pytest.approx(r["robust_ms"] / r["detect_ms"])
    paper = gradient_sampling_ops(GradientSamplingParams(distortion=True), PAPER_CAMERA).to_dict()
    robust = robust_ops(RobustParams(), PAPER_CAMERA).to_dict()
    assert r["ops"]["gradient-sampling"] == paper and r["ops"]["robust"] == robust
    assert r["ops"]["ratio_robust"]["reads"] == pytest.approx(robust["total"]["reads"] / paper["total"]["reads"])
    assert "rendered" not in r


def test_both_detectors_on_a_rendered_sequence(tmp_path):
    spec = first_camera(with_overrides(load_spec("paper-plains"), frames=2, resolution=(160, 120)))
    info = renderer_info("analytic")
    create_or_open(tmp_path, spec, info, render_settings(info, 1, False, False))
    with pytest.raises(HorizonBenchError, match="no rendered image"):
        rendered_speed(tmp_path, 5)
    render_pending(tmp_path, RenderJob(renderer="analytic", quality={"samples": 1}, share=False))
    r = rendered_speed(tmp_path, 5)
    assert r["frame"] == "160x120" and r["images"] == 2
    assert r["ratio_robust"] == pytest.approx(r["robust_ms"] / r["detect_ms"])


def test_bench_detect_prints_robust_and_the_operation_counts():
    out = CliRunner().invoke(app, ["bench", "detect", "--repeats", "5"], terminal_width=200)
    assert out.exit_code == 0, out.output
    assert "robust, defaults" in out.output and "of the paper's search" in out.output
    paper = gradient_sampling_ops(GradientSamplingParams(distortion=True), PAPER_CAMERA).total
    assert f"{paper.reads:,}" in out.output and "memory_words" in out.output
