"""``horizon-bench bench fxp`` and ``bench fpga``: the fixed-point detector and the search core
in RTL (the benchmarks are ``benchmark.perf.fxp`` and ``benchmark.perf.fpga``)."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import json_option
from horizon_bench.core.jsontext import json_text
from rich.console import Console
from rich.table import Table

DIFFERENCES = (
    "Differences: ours is fixed point (formats/default.toml), theirs floating point from Vitis HLS; our\n"
    "pipeline evaluates one grid point per cycle (each pixel serves two candidates) while the HLS loop\n"
    "nest is slower; the frame memory is outside our core (theirs: 2 BRAM_18K); pre- and post-calculation\n"
    "(AHRS prior, winner's line) stay in the emulation, not in our counts; Yosys counts are pre-P&R\n"
    "estimates, Vivado's are post-implementation; our clock is from nextpnr on a Lattice ECP5, not UltraScale+."
)


def bench_fxp(
    formats: str = typer.Option("default", "--formats", help="Design timed (in detector/fpga/formats/, or a file)."),
    repeats: int = typer.Option(200, "--repeats", min=5, help="Timed frames (the median is reported)."),
    compare: list[Path] = typer.Option(
        [],
        "--compare",
        help="Sequence directories for the agreement with the float detector (repeatable; "
        "default: every data/sequences/*; labels-only ones get analytic images).",
    ),
    compare_formats: str = typer.Option(
        "generous", "--compare-formats", help="Design compared with the float detector."
    ),
    as_json: bool = json_option(),
) -> None:
    """The fixed-point detector: frames per minute of the numba fast path at the paper's parameters
    on a 1928x1208 frame on one core, and how often generous formats pick the float detector's
    candidate on sequences (same candidate, a neighbouring one, or another)."""
    from horizon_bench.benchmark.perf.fxp import fxp_speed

    result = fxp_speed(formats, repeats, compare, compare_formats)
    if as_json:
        typer.echo(json_text(result))
        return
    Console().print(
        f"gradient-sampling-fxp ({formats}) on {result['machine']['cpu']}, one core: {result['fxp_ms']:.2f} ms per"
        f" frame, {result['frames_per_minute']:,.0f} frames per minute"
    )
    counts = list(result["agreement_total"])  # pairs, same, neighbour, other, validity
    t = Table(title=f"{compare_formats} formats against the float detector")
    for col in ("sequence", *counts, "same %"):
        t.add_column(col, justify="left" if col == "sequence" else "right")
    everything = {**result["agreement_total"], "same_pct": result["same_pct"]}
    for name, a in {**result["agreement"], "all": everything}.items():
        pct = "-" if a["same_pct"] is None else f"{a['same_pct']:.2f}"
        t.add_row(Path(name).name, *(str(a[k]) for k in counts), pct)
    Console().print(t)


def _fmt(v, digits: int = 0) -> str:
    return "-" if v is None else (f"{v:,.{digits}f}" if isinstance(v, float) else f"{v:,}")


def _ratio(a, b) -> str:
    return "" if a is None or not b else f" ({a / b:.2f}x)"


def bench_fpga(
    synth_missing: bool = typer.Option(
        False, "--synth", help="Synthesize configurations missing from the cache (minutes each; Yosys, nextpnr)."
    ),
    as_json: bool = json_option(),
) -> None:
    """The search core in RTL beside the paper's Table 1: cycles per frame (simulated at a small search,
    scaled by the core's exact cycle formula, which the simulation checks), the ECP5 85k clock from
    nextpnr, time per frame, and LUT/FF/DSP/BRAM from Yosys synth_xilinx for UltraScale+ (cached
    under results/hardware/)."""
    from horizon_bench.benchmark.perf.fpga import fpga_table

    result = fpga_table(synth_missing)
    if as_json:
        typer.echo(json_text(result, default=str))
        return
    cols = result["configs"]
    t = Table(title="Search core in RTL (ours) beside Table 1 of Hiba et al. 2020 (paper), ours/paper in brackets")
    t.add_column("")
    for c in cols:
        t.add_column(c["config"], justify="right")
    t.add_row("cycles per frame (sim-checked formula)", *(_fmt(c["cycles"]) for c in cols))
    lanes = ["/".join(_fmt(v) for v in c["cycles_4_lanes"].values()) if "cycles_4_lanes" in c else "-" for c in cols]
    t.add_row("4 lanes: over rotations / over samples", *lanes)
    checked = [f"{c['bit_identical_small']}, {c['sim_cycles_small'] == c['formula_small']}" for c in cols]
    t.add_row("small search: sim = emulation, sim = formula", *checked)
    t.add_row("clock MHz: ours ECP5-85k / paper UltraScale+",
              *(f"{_fmt(c['clock_mhz'], 1)} / {c['paper']['clock_mhz']:.0f}" for c in cols))  # fmt: skip
    t.add_row("ms per frame: ours at ECP5 clock / paper",
              *(f"{_fmt(c['time_ms'], 3)} / {c['paper']['time_ms']}" for c in cols))  # fmt: skip
    t.add_row("ms per frame: ours at the paper's clock",
              *(f"{_fmt(c['time_ms_at_paper_clock'], 3)}{_ratio(c['time_ms_at_paper_clock'], c['paper']['time_ms'])}"
                for c in cols))  # fmt: skip
    for key in ("LUT", "FF", "DSP", "BRAM_18K"):
        vals = [((c["xcup"] or {}).get("counts") or {}).get(key) for c in cols]
        cells = [f"{_fmt(v)} / {c['paper'][key]:,}{_ratio(v, c['paper'][key])}"
                 for v, c in zip(vals, cols, strict=True)]  # fmt: skip
        t.add_row(f"{key}: ours xcup / paper", *cells)
    Console().print(t)
    Console().print(DIFFERENCES)
    for n in result["notes"]:
        Console().print(f"note: {n}")
