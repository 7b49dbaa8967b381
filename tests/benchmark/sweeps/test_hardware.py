"""The hardware sweep: its file, the Pareto front over error, latency and LUTs, a tiny run (synthesis
replaced by a stub, through the loader of every kind) and the leaderboard's section."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from horizon_bench.benchmark.sweeps import hardware
from horizon_bench.benchmark.sweeps.common import pareto_front
from horizon_bench.benchmark.sweeps.files import display_grid, run_sweep_file, sweep_kind
from horizon_bench.core.errors import HorizonBenchError

from tests.conftest import write_analytic_sequence

RESULTS = str(Path(__file__).parents[3] / "results" / "sweeps")


def test_the_committed_sweep_file_loads_and_dispatches():
    path = RESULTS + "/hardware.toml"
    sweep = hardware.load_hardware_sweep(path)
    assert sweep_kind(path) == "hardware"
    assert sweep_kind(RESULTS + "/fixed-point.toml") == "fixed-point"
    assert len(sweep.designs) * len(sweep.searches) <= hardware.MAX_CONFIGS


def test_a_bad_design_is_refused(tmp_path):
    text = open(RESULTS + "/hardware.toml").read().replace("narrow = {", "narrow = { wires = 3,")
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(HorizonBenchError, match="wires"):
        hardware.load_hardware_sweep(tmp_path / "bad.toml")


def test_pareto_front_minimizes_all_three():
    t = pd.DataFrame({"error_deg": [1.0, 0.5, 0.5, 2.0, 0.4], "latency_ms": [1.0, 2.0, 2.0, 3.0, 0.5],
                      "LUT": [100, 200, 300, 50, math.nan]})  # fmt: skip
    # row 2 is row 1 with more LUTs; row 3 has the fewest LUTs; row 4 is not synthesized
    assert pareto_front(t.error_deg, t.latency_ms, t.LUT).tolist() == [True, True, False, True, False]


def test_a_tiny_sweep_writes_csv_png_and_section(tmp_path, monkeypatch):
    root = write_analytic_sequence(tmp_path / "seq", frames=2, resolution=(160, 120))

    def fake_cost(roms, params, **_):
        lut = 1000 + roms.design.total_bits  # fewer bits, fewer LUTs
        cyc = int(roms.rot_cos.size * roms.offsets.size * roms.shifts.size)
        return {"cycles": cyc, "clock_mhz": 100.0, "time_ms": cyc / 1e5, "LUT": lut, "FF": 1, "DSP": 2,
                "BRAM_18K": 0, "clock_source": "stub", "key": "k"}  # fmt: skip

    monkeypatch.setattr("horizon_bench.detector.fpga.rtl.cost.hardware_cost", fake_cost)
    (tmp_path / "hw.toml").write_text(f"""
name = "hw"
[sequence]
path = "{root}"
[params]
deg_range = 2.0
shift_range_px = 10.0
[designs]
default = {{}}
narrow = {{ coordinates = 15, trig = 8, distortion = 10, accumulator = 19 }}
[[searches]]
samples = 8
deg_step = 1.0
shift_step_px = 5.0
[[searches]]
samples = 8
deg_step = 1.0
shift_step_px = 2.5
""")
    csv = run_sweep_file(tmp_path / "hw.toml", data=tmp_path / "data", out_dir=tmp_path / "out").csv
    t = pd.read_csv(csv)
    assert len(t) == 4 and t.pareto_front.any() and (tmp_path / "out" / "hw.png").stat().st_size > 10_000
    assert np.allclose(t.error_deg, (t.roll_mae_deg + t.pitch_mae_deg) / 2) and t.error_deg.notna().all()
    assert (t[t.design == "narrow"].LUT.to_numpy() < t[t.design == "default"].LUT.to_numpy()).all()
    md = hardware.hardware_section(csv, level=3)
    assert md.startswith("### Resource-time trade-offs") and md.count("\n| ") == 5  # header + 4 rows
    assert hardware.hardware_table(csv).shape[0] == 4
    assert hardware.hardware_section(tmp_path / "missing.csv") == ""
    assert display_grid(csv).equals(hardware.hardware_table(csv))


def test_display_grid_prefers_the_parameter_sweeps_grid(tmp_path):
    assert display_grid(tmp_path / "none.csv") is None
    p = Path(RESULTS + "/gradient-sampling.csv")
    if p.is_file():
        assert "Pareto" in display_grid(p).columns
