"""A sweep file of any kind: which kind it is, its loader and its run, and the table shown under a
published sweep's plot. The kind is told by the file's tables: ``[designs]`` a hardware sweep
(``sweeps.hardware``), ``[words]`` a fixed-point sweep (``sweeps.fixed_point``), anything else a
grid sweep (``sweeps.grid``, whose loader then says what is wrong with the file)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import pandas as pd
from horizon_bench.benchmark.suite import DEFAULT_DATA
from horizon_bench.benchmark.sweeps.common import DEFAULT_OUT
from horizon_bench.benchmark.sweeps.fixed_point import FixedPointSweep, load_fixed_point_sweep, run_fixed_point_sweep
from horizon_bench.benchmark.sweeps.grid import GridSweep, grid_table, load_grid_sweep, run_grid_sweep
from horizon_bench.benchmark.sweeps.hardware import (
    HardwareSweep,
    hardware_table,
    load_hardware_sweep,
    run_hardware_sweep,
)
from horizon_bench.core.progress import Progress

Kind = Literal["grid", "fixed-point", "hardware"]
AnySweep = GridSweep | FixedPointSweep | HardwareSweep


def sweep_kind(path: str | Path) -> Kind:
    """The kind of the sweep file at ``path``, from its tables (an unreadable file: "grid")."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return "grid"  # the grid loader reports what is wrong with the file
    if isinstance(data.get("designs"), dict):
        return "hardware"
    return "fixed-point" if isinstance(data.get("words"), dict) else "grid"


def load_sweep(path: str | Path) -> AnySweep:
    """Read and check the sweep file at ``path`` with its kind's loader; every error is one line
    naming the file and the key."""
    loader = {"grid": load_grid_sweep, "fixed-point": load_fixed_point_sweep, "hardware": load_hardware_sweep}
    return loader[sweep_kind(path)](path)


@dataclass(frozen=True)
class SweepRun:
    """What a sweep run wrote: its table's path (the plot is beside it, ``.png``), its kind, its
    number of runs, and for a grid sweep its Pareto front (per AHRS tier, fastest first)."""

    csv: Path
    kind: Kind
    runs: int
    front: pd.DataFrame | None = None


def run_sweep_file(
    path: str | Path,
    progress: Progress | None = None,
    data: Path = DEFAULT_DATA,
    out_dir: Path = DEFAULT_OUT,
    **cluster: Any,
) -> SweepRun:
    """Run the sweep file at ``path`` of any kind (sequences under ``data``); writes
    ``out_dir/NAME.csv`` and ``NAME.png``. ``cluster``: ``workers``, ``scheduler``
    (``core.tasks.open_client``) and ``wait`` (for each sequence's lock)."""
    kind = sweep_kind(path)
    if kind == "hardware":
        csv = run_hardware_sweep(path, progress, data, out_dir, **cluster)
    elif kind == "fixed-point":
        csv = run_fixed_point_sweep(path, progress, data, out_dir, **cluster)
    else:
        sweep = load_grid_sweep(path)
        table = run_grid_sweep(sweep, data, out_dir, progress, **cluster)
        front = table[table.pareto].sort_values(["ahrs", "ms_per_frame"])
        return SweepRun(Path(out_dir) / f"{sweep.name}.csv", kind, len(table), front)
    return SweepRun(csv, kind, len(pd.read_csv(csv)))


def display_grid(csv_path: Path) -> pd.DataFrame | None:
    """The table the HTML report shows under a sweep's plot: a grid sweep's whole grid
    (``grid.grid_table``), else a hardware sweep's configurations, else None."""
    grid = grid_table(csv_path)
    return grid if grid is not None else hardware_table(csv_path)
