"""Parameter sweeps: a grid over detector parameters and AHRS tiers, with the accuracy-time front.

A sweep file names one sequence (as a suite entry, with a list of AHRS tiers), one detector and
a grid of its parameters. Every grid point is a detection run on every tier's sequence; the
table and a plot of error against time per frame, Pareto front marked, go to results/sweeps/.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from pathlib import Path
from typing import Annotated, Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from horizon_bench.benchmark.figures import png_bytes
from horizon_bench.benchmark.publish import publish, publish_table
from horizon_bench.benchmark.suite import DEFAULT_DATA, SequenceEntry, generate_sequence, sequence_dir
from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError
from horizon_bench.core.tables import detections_path, read_detections
from horizon_bench.detector.base import make_detector
from horizon_bench.scenes.spec import AhrsTierName, load_toml_model
from pydantic import AfterValidator, BaseModel, ConfigDict, Field


def distinct(values: list) -> list:
    """``values`` if no two are equal; a swept list with a repeated value would give the same run
    twice, as two rows of which one may sit on a Pareto front and the other not."""
    for i, v in enumerate(values):
        # Pairwise ==, not a set: grid values need not be hashable, and 1 == 1.0 is the same run.
        if any(v == w for w in values[:i]):
            raise ValueError(f"{v!r} is repeated; every value of a swept list must be distinct")
    return values


# A swept list (of the grid, the AHRS tiers, the fixed-point word lengths, the hardware searches).
Distinct = AfterValidator(distinct)


class Sweep(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")
    description: str = ""
    sequence: SequenceEntry
    ahrs: Annotated[list[AhrsTierName], Field(min_length=1), Distinct]
    detector: str = "gradient-sampling"
    grid: dict[str, Annotated[list[Any], Field(min_length=1), Distinct]] = Field(min_length=1)

    def entry(self, tier: str) -> SequenceEntry:
        """The suite entry of the sweep's sequence with AHRS tier ``tier``."""
        return SequenceEntry(**{**self.sequence.model_dump(exclude_unset=True), "ahrs": tier})


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a parameter sweep file; every error is one line naming the file and the key."""
    p = Path(path)
    sweep = load_toml_model(p, Sweep, "sweep")[0]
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
    for params in grid_points(sweep.grid):
        try:
            make_detector(sweep.detector, params)
        except HorizonBenchError as exc:
            raise HorizonBenchError(f"{p}: grid: {exc}") from None
    return sweep


def grid_points(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    keys = sorted(grid)
    return [dict(zip(keys, values, strict=True)) for values in itertools.product(*(grid[k] for k in keys))]


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Mask of the points no other point beats in both cost and error."""
    order = np.lexsort((error, cost))
    front = np.zeros(len(cost), dtype=bool)
    best = np.inf
    for i in order:
        if error[i] < best:
            front[i] = True
            best = error[i]
    return front


def run_sweep(
    sweep: Sweep,
    data: Path = DEFAULT_DATA,
    out_dir: Path = Path("results/sweeps"),
    progress=None,
    workers: int = 1,
    scheduler: str | None = None,
    wait: bool = False,
) -> pd.DataFrame:
    """Run every grid point on every tier's sequence (rendered first where missing); writes
    ``out_dir/NAME.csv`` and ``NAME.png``. Each sequence is locked while its work runs (``wait``:
    wait for another holder); ``scheduler`` or ``workers`` > 1 render, detect and score on a Dask cluster."""
    from horizon_bench.core.tasks import open_client

    points = grid_points(sweep.grid)
    for p in points:
        make_detector(sweep.detector, p)  # refuse a bad grid before rendering anything
    with open_client(workers, scheduler) as client:
        rows = [row for tier in sweep.ahrs for row in _run_tier(sweep, tier, points, data, progress, wait, client)]
    table = pd.DataFrame(rows)
    table["error_deg"] = 0.5 * (table.roll_mae_deg + table.pitch_mae_deg)
    table["pareto"] = False
    for tier in sweep.ahrs:
        sel = table.ahrs == tier
        table.loc[sel, "pareto"] = pareto_front(table[sel].ms_per_frame.to_numpy(), table[sel].error_deg.to_numpy())
    publish_table(out_dir, sweep.name, table, plot_front(table, sweep.name, sweep.detector))
    return table


def _run_tier(sweep: Sweep, tier: str, points: list[dict], data: Path, progress, wait: bool, client) -> list[dict]:
    """The sweep's rows on the sequence of AHRS tier ``tier``, under that sequence's lock."""
    from horizon_bench.benchmark.scoring import score_all
    from horizon_bench.core.locking import sequence_lock
    from horizon_bench.detector.runner import run_on_sequence
    from horizon_bench.scenes.sequence import read_sequence

    entry = sweep.entry(tier)
    root = sequence_dir(data, entry)
    rows = []
    with sequence_lock(root, wait, f"sweep {sweep.name}"):
        generate_sequence(entry, root, 1, progress, client)
        seq = read_sequence(root)
        names = []
        for k, params in enumerate(points):
            tag = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:10]
            names.append(f"sweep-{tag}")
            run_on_sequence(seq, make_detector(sweep.detector, params), names[-1], client=client)
            if progress:
                progress(f"sweep {tier}", k + 1, len(points) + 1)
        scores = score_all(seq, names, client)
        for params, name in zip(points, names, strict=True):
            s = scores[name]
            det = read_detections(detections_path(seq.root, name))
            rows.append({"ahrs": tier, **params, "roll_mae_deg": s["roll_mae_deg"], "pitch_mae_deg": s["pitch_mae_deg"],
                         "mask_error_pct": s["mask_error_pct"], "auc_hlw": s["auc_hlw"],
                         "valid_frames": s["valid_frames"], "frames": s["frames"],
                         "ms_per_frame": 1000.0 * float(np.median(det.runtime_s))})  # fmt: skip
        if progress:
            progress(f"sweep {tier}", len(points) + 1, len(points) + 1)
    return rows


# The columns run_sweep writes besides the grid's parameters.
RESULT_COLUMNS = ("ahrs", "roll_mae_deg", "pitch_mae_deg", "mask_error_pct", "auc_hlw", "valid_frames", "frames",
                  "ms_per_frame", "error_deg", "pareto")  # fmt: skip


# The result columns a grid table's readers compute with.
GRID_NUMBERS = ("roll_mae_deg", "pitch_mae_deg", "mask_error_pct", "auc_hlw", "ms_per_frame", "error_deg")


def grid_keys(table: pd.DataFrame) -> list[str]:
    """The grid's parameter names in a sweep table (every column that is not a result)."""
    return sorted(c for c in table.columns if c not in RESULT_COLUMNS)


class SweepFileError(HorizonBenchError):
    """A file in a sweeps folder that is not what a sweep publishes (corrupt, truncated, foreign)."""


def read_sweep_csv(
    csv_path: Path,
    marks: set[str],
    numbers: tuple[str, ...],
    counts: tuple[str, ...] = (),
    columns: tuple[str, ...] = (),
) -> pd.DataFrame | None:
    """The published sweep table at ``csv_path`` if it is of the kind whose columns include ``marks``;
    None when there is no such file or it is another kind's. A file that is not a CSV table, has no
    rows, lacks one of the ``numbers`` columns (NaN allowed), ``counts`` (no value missing: a
    truncated file) or ``columns`` (any), or holds other than numbers in the first two, is a
    :class:`SweepFileError` naming the file (and the column)."""
    p = Path(csv_path)
    if not p.is_file():
        return None
    try:
        t = pd.read_csv(p)
    except (OSError, ValueError) as exc:  # pandas' parser errors and undecodable bytes are ValueErrors
        why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise SweepFileError(f"{p}: not a sweep table ({why})") from None
    if not marks <= set(t.columns):
        return None
    if t.empty:
        raise SweepFileError(f"{p}: a sweep table without rows")
    for c in (*numbers, *counts, *columns):
        if c not in t.columns:
            raise SweepFileError(f"{p}: the sweep table has no column {c!r}")
        if c not in columns and not pd.api.types.is_numeric_dtype(t[c]):
            bad = t[c][pd.to_numeric(t[c], errors="coerce").isna() & t[c].notna()]
            shown = repr(bad.iloc[0]) if len(bad) else str(t[c].dtype)
            raise SweepFileError(f"{p}: column {c!r} of the sweep table holds {shown}, must be numbers")
        if c in counts and t[c].isna().any():
            raise SweepFileError(f"{p}: column {c!r} of the sweep table misses values (a truncated file?)")
    return t


def _g(v: Any) -> str:
    """A grid parameter's value for display: a number in its shortest form, anything else as it is."""
    return f"{v:g}" if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def _point_label(r: pd.Series, keys: list[str]) -> str:
    return ", ".join(f"{k}={_g(r[k])}" for k in keys) + f": {r.error_deg:.2f} deg, {r.ms_per_frame:.2f} ms"


def _label_front(a, front: pd.DataFrame, keys: list[str]) -> None:
    """Label the front's points in a column right of the axes, joined to them by leader lines.

    Grid points crowd along the front, so labels next to them overlap; in a column outside the axes
    they cannot. Along a front, error falls as time rises, so giving the highest label to the
    point of highest error keeps any two leader lines from crossing.
    """
    f = front.sort_values(["error_deg", "ms_per_frame"], ascending=[False, True])
    n = len(f)
    for i, (_, r) in enumerate(f.iterrows()):
        y_text = 0.97 - 0.94 * i / (n - 1) if n > 1 else 0.5
        a.annotate(_point_label(r, keys), (r.ms_per_frame, r.error_deg), xytext=(1.04, y_text),
                   textcoords="axes fraction", ha="left", va="center", fontsize=8,
                   arrowprops={"arrowstyle": "-", "color": "C3", "lw": 0.6, "alpha": 0.6, "shrinkB": 3,
                               "relpos": (0, 0.5)})  # fmt: skip


def plot_front(table: pd.DataFrame, name: str, detector: str | None = None) -> bytes:
    """Error against time per frame for each AHRS tier, Pareto front joined and labelled (PNG bytes)."""
    from matplotlib.ticker import FuncFormatter

    tiers = list(dict.fromkeys(table.ahrs))
    keys = grid_keys(table)
    height = 4.6 * len(tiers)
    fig, ax = plt.subplots(len(tiers), 1, figsize=(12, height), squeeze=False)
    # Room on the right for the column of labels.
    fig.subplots_adjust(left=0.07, right=0.56, top=1 - 0.9 / height, bottom=0.5 / height, hspace=0.35)
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for a, tier in zip(ax[:, 0], tiers, strict=True):
        t = table[table.ahrs == tier]
        front = t[t.pareto.astype(bool)]
        a.scatter(t.ms_per_frame, t.error_deg, s=18, color="0.6", label="grid point", zorder=2)
        f = front.sort_values("ms_per_frame")
        a.plot(f.ms_per_frame, f.error_deg, "o-", color="C3", ms=5, label="Pareto front", zorder=3)
        _label_front(a, front, keys)
        # Log axes: the grid spans a decade in error, and the front sits at its bottom.
        title = f"{detector}, AHRS {tier}" if detector else f"AHRS {tier}"
        a.set(xscale="log", yscale="log", xlabel="median time per frame (ms)",
              ylabel="mean of roll and pitch MAE (deg)", title=title)  # fmt: skip
        for axis in (a.xaxis, a.yaxis):
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(plain)
        a.tick_params(which="minor", labelsize=7)
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"sweep {name}: what each extra candidate buys (front labelled; whole grid in the leaderboard)")
    return png_bytes(fig)


def plot_sweep(csv_path: Path, png_path: Path, detector: str | None = None) -> Path:
    """Redraw a sweep's plot from its CSV alone (no detection run). The detector's name, for the
    titles, comes from the sweep file beside the CSV (NAME.toml) unless given."""
    csv_path = Path(csv_path)
    if detector is None and csv_path.with_suffix(".toml").is_file():
        detector = load_sweep(csv_path.with_suffix(".toml")).detector
    png_path = Path(png_path)
    return publish(png_path.parent, {png_path.name: plot_front(pd.read_csv(csv_path), csv_path.stem, detector)})[0]


def grid_table(csv_path: Path) -> pd.DataFrame | None:
    """A sweep's whole grid as display strings, one row per tier and grid point, cheapest first
    within a tier; None when there is no such CSV or it is not a grid sweep's (no ``pareto`` column),
    a :class:`SweepFileError` when it is not a readable one."""
    t = read_sweep_csv(csv_path, {"pareto", "ahrs"}, GRID_NUMBERS, ("valid_frames", "frames"))
    if t is None:
        return None
    keys = grid_keys(t)
    t = t.sort_values(["ahrs", "ms_per_frame"], kind="stable")
    out = pd.DataFrame({"AHRS": t.ahrs.astype(str)})
    for k in keys:
        out[k] = [_g(v) for v in t[k]]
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
    if t is None:
        return ""
    lines = ["| " + " | ".join(t.columns) + " |", "|" + "---|" * len(t.columns)]
    lines += ["| " + " | ".join(row) + " |" for row in t.itertuples(index=False)]
    return "\n".join(lines)
