"""The hardware cost a fixed-point detection carries: cycles from the formula, clock and counts from the
synthesis cache (never synthesized here), written into NAME.json by the runner, read by score and the
leaderboard."""

from __future__ import annotations

import json

import pytest
from horizon_bench.benchmark.leaderboard import HW_COLUMNS, hardware_columns, table_columns
from horizon_bench.benchmark.scoring import score_one
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.fpga.rtl import cost, synth
from horizon_bench.detector.fpga.rtl.core import CoreParams, cycles_per_frame
from horizon_bench.detector.fpga.rtl.table1 import SMALL_CAMERA, SMALL_SPEC
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.sequence import read_sequence

from tests.conftest import write_analytic_sequence

SMALL = {"samples": 8, "deg_range": 2.0, "deg_step": 1.0, "shift_range_px": 10.0, "shift_step_px": 5.0}


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    """Both synthesis cache folders empty (the committed results are not looked at)."""
    for name in ("TABLE1_DIR", "CACHE_DIR"):
        d = tmp_path / name
        d.mkdir()
        monkeypatch.setattr(synth, name, d)
    return tmp_path / "CACHE_DIR"


def _small_roms(distort: bool = True):
    from horizon_bench.detector.fpga.formats import load_design
    from horizon_bench.detector.fpga.roms import SearchSpec, build_roms
    from horizon_bench.scenes.attitude import Mount

    spec = SearchSpec(**{**SMALL_SPEC.__dict__, "distort": distort})
    return build_roms(load_design("default"), SMALL_CAMERA, Mount(), spec)


def test_cost_without_synthesis_uses_the_formula_and_the_papers_clock(empty_cache):
    roms = _small_roms()
    hw = cost.hardware_cost(roms)
    assert hw["cycles"] == cycles_per_frame(roms, CoreParams("speed", 1))
    assert hw["clock_mhz"] == 100.0 and "paper" in hw["clock_source"]  # Table 1: distortion, speed
    assert hw["time_ms"] == pytest.approx(hw["cycles"] / 100e3, abs=1e-4)
    assert hw["LUT"] is None and hw["synthesis"] == "not yet synthesized"
    assert cost.hardware_cost(_small_roms(False), CoreParams("area"))["clock_mhz"] == 72.0


def test_cached_results_give_counts_and_the_routed_clock(empty_cache):
    roms = _small_roms()
    params = CoreParams("speed", 1)
    text = synth.rtlil(roms, params)
    for what, body in (
        ("xcup", {"counts": {"LUT": 1234, "FF": 56, "DSP": 7, "BRAM_18K": 0}}),
        ("ecp5", {"fmax_mhz": 50.0}),
    ):
        (empty_cache / f"{what}-{synth.design_key(roms, params, what, text)}.json").write_text(json.dumps(body))
    hw = cost.hardware_cost(roms, params)
    assert (hw["LUT"], hw["DSP"], hw["clock_mhz"]) == (1234, 7, 50.0)
    assert hw["time_ms"] == pytest.approx(hw["cycles"] / 50e3, abs=1e-4)
    assert "LUT 1,234" in cost.summary_line(hw)


def test_combine_keeps_the_costliest_camera():
    a = {"cycles": 10, "key": "a"}
    b = {"cycles": 20, "key": "b"}
    out = cost.combine({"cam0": a, "cam1": b})
    assert out["cycles"] == 20 and out["costliest_camera"] == "cam1" and out["cameras"] == ["cam0", "cam1"]
    assert "per_camera" not in cost.combine({"cam0": a, "cam1": {**a}})


def test_runner_writes_the_cost_and_score_and_leaderboard_show_it(tmp_path, empty_cache):
    root = write_analytic_sequence(tmp_path / "seq", frames=2, resolution=(160, 120))
    det = make_detector("gradient-sampling-fxp", SMALL)
    run_on_sequence(read_sequence(root), det, "fxp")
    meta_path = root / "detections" / "fxp.json"
    hw = json.loads(meta_path.read_text())["hardware"]
    seq = read_sequence(root)
    assert hw["cycles"] == cycles_per_frame(det.roms(seq.calibration(seq.camera_names[0])), cost.DEFAULT_CORE)
    assert hw["LUT"] is None and str(meta_path) in hw["command"]
    assert score_one(seq, "fxp")["hardware"]["cycles"] == hw["cycles"]
    assert json.loads((root / "scores" / "fxp.json").read_text())["hardware"] == hw
    cols = hardware_columns(meta_path)
    assert cols["hw_cycles"] == hw["cycles"] and cols["hw_LUT"] != cols["hw_LUT"]  # NaN: not synthesized
    import pandas as pd

    assert table_columns(pd.DataFrame([cols]))[-len(HW_COLUMNS) :] == HW_COLUMNS
    assert hardware_columns(tmp_path / "none.json") == {}
