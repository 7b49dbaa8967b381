"""Parameter sweeps: a grid over detector parameters and AHRS tiers, with the accuracy-time front.

A grid sweep file names one sequence (as a suite entry, with a list of AHRS tiers), one detector
and a grid of its parameters. Every grid point is a detection run on every tier's sequence; the
table and a plot of error against time per frame, Pareto front marked, go to results/sweeps/.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pandas as pd
from horizon_bench.benchmark.publish import publish, publish_table
from horizon_bench.benchmark.scoring import score_all
from horizon_bench.benchmark.suite import DEFAULT_DATA, SequenceEntry, generate_sequence, sequence_dir
from horizon_bench.benchmark.sweeps.common import (
    DEFAULT_OUT,
    Distinct,
    SweepFile,
    grid_points,
    markdown_table,
    pareto_front,
    read_sweep_csv,
)
from horizon_bench.benchmark.sweeps.plots import plot_front, shown
from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError
from horizon_bench.core.files import sha256_bytes
from horizon_bench.core.locking import Wait, sequence_lock
from horizon_bench.core.progress import Progress, Ticks
from horizon_bench.core.tables import detections_path, read_detections
from horizon_bench.core.tasks import open_client
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence
from horizon_bench.scenes.sequence import open_sequence
from horizon_bench.scenes.spec import AhrsTierName, load_toml_model
from pydantic import Field


class GridSweep(SweepFile):
    sequence: SequenceEntry
    ahrs: Annotated[list[AhrsTierName], Field(min_length=1), Distinct]
    detector: str = "gradient-sampling"
    grid: dict[str, Annotated[list[Any], Field(min_length=1), Distinct]] = Field(min_length=1)

    def entry(self, tier: str) -> SequenceEntry:
        """The suite entry of the sweep's sequence with AHRS tier ``tier``."""
        return SequenceEntry(**{**self.sequence.model_dump(exclude_unset=True), "ahrs": tier})

    def points(self) -> list[dict[str, Any]]:
        """Every grid point (parameter -> value), parameters in sorted order."""
        return grid_points({k: self.grid[k] for k in sorted(self.grid)})


def load_grid_sweep(path: str | Path) -> GridSweep:
    """Read and check a grid sweep file; every error is one line naming the file and the key."""
    p = Path(path)
    sweep = load_toml_model(p, GridSweep, "sweep")[0]
    seq = sweep.sequence
    if seq.imported:
        allowed = "a parameter sweep renders its sequence once per tier of ahrs: give sequence.preset"
        raise HorizonBenchError(f"{p}: {InvalidParameterError('sequence.path', str(seq.path), allowed)}")
    if seq.ahrs is not None:
        # Both set would leave one silently overridden by the other.
        allowed = f"the sweep runs every tier of ahrs = {sweep.ahrs}; name the tiers there only"
        raise HorizonBenchError(f"{p}: {InvalidParameterError('sequence.ahrs', seq.ahrs, allowed)}")
    try:
        seq.spec()  # the preset and its overrides, now rather than after rendering
    except HorizonBenchError as exc:
        raise HorizonBenchError(f"{p}: sequence: {exc}") from None
    for params in sweep.points():
        try:
            make_detector(sweep.detector, params)
        except HorizonBenchError as exc:
            raise HorizonBenchError(f"{p}: grid: {exc}") from None
    return sweep


def run_grid_sweep(
    sweep: GridSweep,
    data: Path = DEFAULT_DATA,
    out_dir: Path = DEFAULT_OUT,
    progress: Progress | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    wait: Wait = False,
) -> pd.DataFrame:
    """Run every grid point on every tier's sequence (rendered first where missing); writes
    ``out_dir/NAME.csv`` and ``NAME.png`` and returns the table. Each sequence is locked while
    its work runs (``wait``: as ``open_sequence`` takes it); ``scheduler`` or ``workers`` > 1
    render, detect and score on a Dask cluster."""
    points = sweep.points()
    for p in points:
        make_detector(sweep.detector, p)  # refuse a bad grid before rendering anything
    with open_client(workers, scheduler) as client:
        rows = [row for tier in sweep.ahrs for row in _run_tier(sweep, tier, points, data, progress, wait, client)]
    table = pd.DataFrame(rows)
    table["error_deg"] = 0.5 * (table.roll_mae_deg + table.pitch_mae_deg)
    table["pareto"] = False
    for tier in sweep.ahrs:
        sel = table.ahrs == tier
        table.loc[sel, "pareto"] = pareto_front(table[sel].ms_per_frame, table[sel].error_deg)
    png = plot_front(table, sweep.name, grid_keys(table), sweep.detector)
    publish_table(out_dir, sweep.name, table, png)
    return table


def run_name(params: dict[str, Any]) -> str:
    """The detection name of a grid point's run: the same parameters, the same name (and run)."""
    return "sweep-" + sha256_bytes(json.dumps(params, sort_keys=True).encode())[:10]


def _run_tier(sweep: GridSweep, tier: str, points: list[dict], data: Path, progress, wait: Wait, client) -> list[dict]:
    """The sweep's rows on the sequence of AHRS tier ``tier``, under that sequence's lock."""
    entry = sweep.entry(tier)
    root = sequence_dir(data, entry)
    what = f"sweep {sweep.name}"
    ticks = Ticks(progress, f"sweep {tier}", len(points) + 1)
    rows = []
    # The lock from before the sequence exists (it is made here), then open_sequence within it.
    with sequence_lock(root, wait, what):
        generate_sequence(entry, root, 1, progress, client)
        with open_sequence(root, what) as seq:
            names = [run_name(params) for params in points]
            for params, name in zip(points, names, strict=True):
                run_on_sequence(seq, make_detector(sweep.detector, params), name, client=client)
                ticks()
            scores = score_all(seq, names, client)
            for params, name in zip(points, names, strict=True):
                s = scores[name]
                det = read_detections(detections_path(seq.root, name))
                rows.append({"ahrs": tier, **params, "roll_mae_deg": s["roll_mae_deg"],
                             "pitch_mae_deg": s["pitch_mae_deg"], "mask_error_pct": s["mask_error_pct"],
                             "auc_hlw": s["auc_hlw"], "valid_frames": s["valid_frames"], "frames": s["frames"],
                             "ms_per_frame": 1000.0 * float(np.median(det.runtime_s))})  # fmt: skip
            ticks.finish()
    return rows


# The columns run_grid_sweep writes besides the grid's parameters.
RESULT_COLUMNS = ("ahrs", "roll_mae_deg", "pitch_mae_deg", "mask_error_pct", "auc_hlw", "valid_frames", "frames",
                  "ms_per_frame", "error_deg", "pareto")  # fmt: skip


# The result columns a grid table's readers compute with.
GRID_NUMBERS = ("roll_mae_deg", "pitch_mae_deg", "mask_error_pct", "auc_hlw", "ms_per_frame", "error_deg")


def grid_keys(table: pd.DataFrame) -> list[str]:
    """The grid's parameter names in a sweep table (every column that is not a result)."""
    return sorted(c for c in table.columns if c not in RESULT_COLUMNS)


def plot_sweep(csv_path: Path, png_path: Path, detector: str | None = None) -> Path:
    """Redraw a grid sweep's plot from its CSV alone (no detection run). The detector's name, for
    the titles, comes from the sweep file beside the CSV (NAME.toml) unless given."""
    csv_path = Path(csv_path)
    if detector is None and csv_path.with_suffix(".toml").is_file():
        detector = load_grid_sweep(csv_path.with_suffix(".toml")).detector
    png_path = Path(png_path)
    table = pd.read_csv(csv_path)
    png = plot_front(table, csv_path.stem, grid_keys(table), detector)
    return publish(png_path.parent, {png_path.name: png})[0]


def grid_table(csv_path: Path) -> pd.DataFrame | None:
    """A grid sweep's whole grid as display strings, one row per tier and grid point, cheapest
    first within a tier; None when there is no such CSV or it is not a grid sweep's (no ``pareto``
    column), a :class:`~horizon_bench.benchmark.sweeps.common.SweepFileError` when it is not a
    readable one."""
    t = read_sweep_csv(csv_path, {"pareto", "ahrs"}, GRID_NUMBERS, ("valid_frames", "frames"))
    if t is None:
        return None
    keys = grid_keys(t)
    t = t.sort_values(["ahrs", "ms_per_frame"], kind="stable")
    out = pd.DataFrame({"AHRS": t.ahrs.astype(str)})
    for k in keys:
        out[k] = [shown(v) for v in t[k]]
    out["roll MAE deg"] = [f"{v:.2f}" for v in t.roll_mae_deg]
    out["pitch MAE deg"] = [f"{v:.2f}" for v in t.pitch_mae_deg]
    out["mean MAE deg"] = [f"{v:.2f}" for v in t.error_deg]
    out["mask err %"] = [f"{v:.2f}" for v in t.mask_error_pct]
    out["AUC HLW"] = [f"{v:.3f}" for v in t.auc_hlw]
    out["valid"] = [f"{v}/{n}" for v, n in zip(t.valid_frames, t.frames, strict=True)]
    out["ms/frame"] = [f"{v:.2f}" for v in t.ms_per_frame]
    out["Pareto"] = ["yes" if p else "" for p in t.pareto.astype(bool)]
    return out.reset_index(drop=True)


def grid_table_markdown(csv_path: Path) -> str:
    """The whole grid of the sweep at ``csv_path`` as a Markdown table ("" where there is none)."""
    t = grid_table(csv_path)
    return "" if t is None else "\n".join(markdown_table(t))
