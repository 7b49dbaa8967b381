"""Hardware sweeps: accuracy against latency against LUTs over fixed-point formats and search sizes.

A hardware sweep file (a ``[designs]`` table and a ``[[searches]]`` list; ``results/sweeps/hardware.toml``)
names one sequence as a fixed-point sweep does, the designs (a base format file and per design the
word lengths of :data:`sweeps.fixed_point.GROUPS` changed from it) and the search sizes (samples,
rotation step, shift step). Every design x search runs ``gradient-sampling-fxp`` on the sequence and
is scored; its core (``strategy``, ``lanes``, ``split``) gives cycles per frame from the exact cycle formula,
latency at the clock (ECP5 P&R if cached, else the paper's Table 1 clock, said in ``clock_source``)
and LUT/FF/DSP/BRAM from Yosys xcup synthesis, each distinct netlist synthesized once and cached in
``results/hardware/`` (committed, so a fresh clone re-synthesizes nothing). The Pareto front
minimizes error (mean of roll and pitch MAE), latency and LUTs together. ``horizon-bench sweep
results/sweeps/hardware.toml`` runs it (``sweeps.files`` tells the kinds apart).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import pandas as pd
from horizon_bench.benchmark.publish import publish_table
from horizon_bench.benchmark.scoring import detached
from horizon_bench.benchmark.suite import DEFAULT_DATA
from horizon_bench.benchmark.sweeps.common import (
    DEFAULT_OUT,
    Distinct,
    SweepModel,
    grid_points,
    markdown_table,
    pareto_front,
    read_sweep_csv,
)
from horizon_bench.benchmark.sweeps.fixed_point import (
    GROUPS,
    DesignSweep,
    check_cameras,
    detect_all,
    frame_images,
    prepare_sequence,
    score,
    vary,
)
from horizon_bench.benchmark.sweeps.plots import plot_hardware
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.progress import Progress, Ticks
from horizon_bench.core.tasks import map_tasks, open_client
from horizon_bench.detector.base import Detector, make_detector
from horizon_bench.detector.fpga.formats import load_design
from horizon_bench.scenes.spec import load_toml_model
from pydantic import Field, field_validator

MAX_CONFIGS = 24  # each is a detection run and (once) a synthesis of up to a minute
OBJECTIVES = ("error_deg", "latency_ms", "LUT")


class Search(SweepModel):
    """One search size: base points per line, rotation step (deg), shift step along the normal (px)."""

    samples: Annotated[int, Field(ge=3, le=200)]
    deg_step: Annotated[float, Field(gt=0.0, le=15.0)]
    shift_step_px: Annotated[float, Field(gt=0.0, le=120.0)]

    @property
    def label(self) -> str:
        return f"S{self.samples}/{self.deg_step:g}deg/{self.shift_step_px:g}px"


class HardwareSweep(DesignSweep):
    """``formats`` is the base design of every entry of ``designs``; ``params`` the search parameters
    other than a search size's, the same for every configuration."""

    strategy: Literal["speed", "area"] = "speed"
    lanes: Annotated[int, Field(ge=1, le=8)] = 1
    split: Literal["rotations", "samples"] = "rotations"  # what the speed core's lanes run side by side
    # ecp5: each core's clock from nextpnr on the ECP5-85k (synthesized and routed once, cached);
    # paper: the paper's Table 1 clock for the core's strategy and distortion (an ECP5 result if cached)
    clock: Literal["ecp5", "paper"] = "ecp5"
    designs: dict[str, dict[str, int]]  # name -> {group: word bits}; {} is the base design
    searches: Annotated[list[Search], Field(min_length=1), Distinct]

    @field_validator("designs")
    @classmethod
    def _designs(cls, v: dict[str, dict[str, int]]) -> dict[str, dict[str, int]]:
        if not v:
            raise ValueError("give at least one design")
        for name, words in v.items():
            bad = sorted(set(words) - set(GROUPS))
            if bad:
                raise ValueError(f"design {name!r}: unknown group(s) {', '.join(bad)} (groups: {', '.join(GROUPS)})")
        seen: dict[tuple, str] = {}
        for name, words in v.items():
            # Two names for one design would be the same runs twice (``distinct`` for the lists).
            same = seen.setdefault(tuple(sorted(words.items())), name)
            if same != name:
                raise ValueError(f"designs {same!r} and {name!r} are the same design; every design must differ")
        return v


def load_hardware_sweep(path: str | Path) -> HardwareSweep:
    """Read and check a hardware sweep file (designs buildable, at most :data:`MAX_CONFIGS` runs)."""
    p = Path(path)
    sweep = load_toml_model(p, HardwareSweep, "hardware sweep")[0]
    n = len(sweep.designs) * len(sweep.searches)
    if not 1 <= n <= MAX_CONFIGS:
        raise HorizonBenchError(f"{p}: {n} configurations; give 1 to {MAX_CONFIGS} (designs x searches)")
    base = load_design(sweep.formats)
    for name, words in sweep.designs.items():
        try:
            vary(base, words, name)
        except HorizonBenchError as exc:
            raise HorizonBenchError(f"{p}: designs.{name}: {exc}") from None
    for s in sweep.searches:
        try:
            make_detector("gradient-sampling-fxp", {**sweep.params, **s.model_dump(), "formats": sweep.formats})
        except HorizonBenchError as exc:
            raise HorizonBenchError(f"{p}: searches ({s.label}): {exc}") from None
    check_cameras(p, sweep.sequence, {**sweep.params, "formats": sweep.formats})
    return sweep


def _detector(sweep: HardwareSweep, design_name: str, search: Search) -> Detector:
    """``gradient-sampling-fxp`` with design ``design_name`` of the sweep and ``search``'s size."""
    det = make_detector("gradient-sampling-fxp", {**sweep.params, **search.model_dump(), "formats": sweep.formats})
    det.design = vary(load_design(sweep.formats), sweep.designs[design_name], design_name)
    return det


def accuracy(seq, images, masks, sweep: HardwareSweep, design_name: str, search: Search) -> dict:
    """Detect and score one design x search (a Dask task on a cluster: it reads nothing from disk
    when given ``masks``, the sky masks' bytes)."""
    det = _detector(sweep, design_name, search)
    table, _ = detect_all(seq, det, images)
    s = score(seq, table, masks)
    return {"total_bits": det.design.total_bits, "roll_mae_deg": s["roll_mae_deg"], "pitch_mae_deg": s["pitch_mae_deg"],
            "error_deg": 0.5 * (s["roll_mae_deg"] + s["pitch_mae_deg"]), "valid_frames": s["valid_frames"],
            "frames": s["frames"], "overflow_total": int(table["ovf_total"].sum())}  # fmt: skip


def run_configuration(seq, sweep: HardwareSweep, design_name: str, search: Search, accurate: dict) -> dict:
    """One row of the table: ``accurate`` (:func:`accuracy`) with the core's cycles, latency and
    synthesis counts (from ``results/hardware/``, synthesized here where missing)."""
    # The core's netlist is amaranth's (the [hardware] extra): imported only where a cost is made,
    # so that reading and publishing hardware sweeps' tables needs none of it.
    from horizon_bench.detector.fpga.rtl import cost, synth
    from horizon_bench.detector.fpga.rtl.core import CoreParams

    det = _detector(sweep, design_name, search)
    cam = seq.camera_names[0]  # the rig's cameras share one netlist (the mount is not in the core)
    core = CoreParams(sweep.strategy, sweep.lanes, split=sweep.split)
    hw = cost.hardware_cost(det.roms(seq.calibration(cam)), core, synthesize_missing=True, cache_dir=synth.TABLE1_DIR,
                         route_missing=sweep.clock == "ecp5")  # fmt: skip
    return {"config": f"{design_name} {search.label}", "design": design_name, **search.model_dump(), **accurate,
            "cycles": hw["cycles"], "clock_mhz": hw["clock_mhz"], "latency_ms": hw["time_ms"],
            "LUT": hw["LUT"], "FF": hw["FF"], "DSP": hw["DSP"], "BRAM_18K": hw["BRAM_18K"],
            "clock_source": hw["clock_source"], "netlist": hw["key"]}  # fmt: skip


def run_hardware_sweep(
    path: str | Path,
    progress: Progress | None = None,
    data: Path = DEFAULT_DATA,
    out_dir: Path = DEFAULT_OUT,
    **cluster: Any,
) -> Path:
    """Run the hardware sweep at ``path``; writes ``out_dir/NAME.csv`` and ``NAME.png``, returns the CSV's path.
    ``cluster``: ``workers`` and ``scheduler`` (:func:`core.tasks.open_client`: the detections,
    and any missing images, run there) and ``wait`` (for the sequence's lock).

    Synthesis missing from ``results/hardware/`` runs here (seconds to a minute per netlist; run a cold
    sweep under ``nice``)."""
    sweep = load_hardware_sweep(path)
    points = grid_points({"design": list(sweep.designs), "search": sweep.searches})
    configs = [(p["design"], p["search"]) for p in points]
    ticks = Ticks(progress, f"hardware sweep {sweep.name}", len(configs))
    with open_client(cluster.get("workers", 1), cluster.get("scheduler")) as client:
        seq = prepare_sequence(sweep, data, progress, client, cluster.get("wait", False))
        images = frame_images(seq, sweep.images == "analytic")
        portable, masks = detached(seq) if client is not None else (seq, None)
        accurate = map_tasks(client, accuracy, (portable, images, masks, sweep), configs, ticks)
    rows = [run_configuration(seq, sweep, d, s, a) for (d, s), a in zip(configs, accurate, strict=True)]
    table = pd.DataFrame(rows)
    table["pareto_front"] = pareto_front(*(table[c] for c in OBJECTIVES))
    table["strategy"], table["lanes"], table["formats"] = sweep.strategy, sweep.lanes, sweep.formats
    table["sequence"], table["images"] = seq.root.name, sweep.images
    return publish_table(out_dir, sweep.name, table, plot_hardware(table, sweep.name))


def _n(v, fmt: str = ",.0f") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


# The columns the leaderboard's table and section compute with (the synthesis counts may be empty).
TABLE_NUMBERS = ("deg_step", "shift_step_px", "roll_mae_deg", "pitch_mae_deg", "error_deg", "clock_mhz", "latency_ms",
                 "LUT", "FF", "DSP")  # fmt: skip
TABLE_COUNTS = ("total_bits", "samples", "frames", "cycles", "lanes")


def _read(csv_path: Path) -> pd.DataFrame | None:
    """A hardware sweep's table, or None when there is no such CSV or it is another sweep's (a
    :class:`~horizon_bench.benchmark.sweeps.common.SweepFileError` when it is not a readable one)."""
    marks = {"latency_ms", "LUT", "pareto_front", "cycles"}
    texts = ("config", "design", "clock_source", "sequence", "images", "formats", "strategy")
    return read_sweep_csv(csv_path, marks, TABLE_NUMBERS, TABLE_COUNTS, texts)


def hardware_table(csv_path: Path) -> pd.DataFrame | None:
    """Every configuration of a hardware sweep as display strings, fastest first (the HTML report's
    grid); None when there is no such CSV or it is another sweep's."""
    t = _read(csv_path)
    if t is None:
        return None
    t = t.sort_values(["latency_ms", "error_deg"], kind="stable")
    return pd.DataFrame({
        "configuration": t.config.astype(str), "bits": [str(int(v)) for v in t.total_bits],
        "samples": [str(int(v)) for v in t.samples], "deg step": [f"{v:g}" for v in t.deg_step],
        "shift px": [f"{v:g}" for v in t.shift_step_px], "roll MAE deg": [f"{v:.2f}" for v in t.roll_mae_deg],
        "pitch MAE deg": [f"{v:.2f}" for v in t.pitch_mae_deg], "cycles": [f"{int(v):,}" for v in t.cycles],
        "MHz": [_n(v, "g") for v in t.clock_mhz], "ms/frame": [f"{v:.3f}" for v in t.latency_ms],
        "LUT": [_n(v) for v in t.LUT], "FF": [_n(v) for v in t.FF], "DSP": [_n(v) for v in t.DSP],
        "Pareto": ["yes" if p else "" for p in t.pareto_front.astype(bool)],
    }).reset_index(drop=True)  # fmt: skip


def hardware_section(csv_path: Path, level: int = 2) -> str:
    """The leaderboard's Markdown section "Resource-time trade-offs" (a heading of ``level``) from a
    hardware sweep's CSV; "" when there is no such CSV or it is another sweep's."""
    csv_path = Path(csv_path)
    t, shown = _read(csv_path), hardware_table(csv_path)
    if t is None or shown is None:
        return ""
    first = t.iloc[0]
    clocks = "; ".join(dict.fromkeys(t.clock_source.astype(str)))
    front = t[t.pareto_front.astype(bool)].sort_values("latency_ms")
    lines = [
        "#" * level + " Resource-time trade-offs",
        "",
        f"`gradient-sampling-fxp` on `{first.sequence}` ({int(first.frames)} frames and cameras, {first.images} "
        f"images) for {t.design.nunique()} designs of the `{first.formats}` formats x "
        f"{len(t) // t.design.nunique()} search sizes, the {first.strategy} core with {int(first.lanes)} lane(s) "
        f"(`{csv_path.name}`, plot `{csv_path.with_suffix('.png').name}`). Error: mean of roll and pitch MAE. "
        f"Latency: the core's exact cycles per frame at its clock ({clocks}). LUT/FF/DSP: Yosys "
        "`synth_xilinx -family xcup`, cached in `results/hardware/`. On the Pareto front no other configuration "
        f"has lower or equal error, latency and LUTs with one of them lower: {len(front)} of {len(t)}, "
        + ", ".join(f"`{r.config}`" for _, r in front.iterrows())
        + ".",
        "",
        *markdown_table(shown),
    ]
    return "\n".join(lines) + "\n"
