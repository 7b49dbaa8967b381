"""Parameter sweeps: a grid over detector parameters and AHRS tiers, with the accuracy-time front.

A sweep file names one sequence (as a suite entry, with a list of AHRS tiers), one detector and
a grid of its parameters. Every grid point is a detection run on every tier's sequence; the
table and a plot of error against time per frame, Pareto front marked, go to results/sweeps/.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from pathlib import Path
from typing import Any, Literal

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from benchmark.figures import png_bytes
from benchmark.suite import DEFAULT_DATA, SequenceEntry, generate_sequence, sequence_dir
from scenes.errors import HorizonBenchError
from scenes.files import atomic_write_bytes, atomic_write_text
from scenes.spec import format_validation_error

Tier = Literal["good", "typical", "poor", "paper-like"]


class Sweep(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")
    description: str = ""
    sequence: dict[str, Any]
    ahrs: list[Tier] = Field(min_length=1)
    detector: str = "gradient-sampling"
    grid: dict[str, list[Any]] = Field(min_length=1)


def load_sweep(path: str | Path) -> Sweep:
    p = Path(path)
    if not p.is_file():
        raise HorizonBenchError(f"{p}: no such sweep file")
    try:
        return Sweep.model_validate(tomllib.loads(p.read_text(encoding="utf-8")))
    except tomllib.TOMLDecodeError as exc:
        raise HorizonBenchError(f"{p}: malformed TOML: {exc}") from None
    except ValidationError as exc:
        raise HorizonBenchError(format_validation_error(exc, str(p))) from None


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
    sweep: Sweep, data: Path = DEFAULT_DATA, out_dir: Path = Path("results/sweeps"), progress=None
) -> pd.DataFrame:
    from benchmark.scoring import score_one
    from detector.base import make_detector
    from detector.runner import run_on_sequence
    from scenes.sequence import read_sequence

    points = grid_points(sweep.grid)
    for p in points:
        make_detector(sweep.detector, p)  # refuse a bad grid before rendering anything
    rows = []
    for tier in sweep.ahrs:
        entry = SequenceEntry(**{**sweep.sequence, "ahrs": tier})
        root = sequence_dir(data, entry)
        root.mkdir(parents=True, exist_ok=True)
        generate_sequence(entry, root, 1, progress)
        seq = read_sequence(root)
        for k, params in enumerate(points):
            tag = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:10]
            name = f"sweep-{tag}"
            run_on_sequence(seq, make_detector(sweep.detector, params), name)
            s = score_one(seq, name)
            det = pd.read_parquet(seq.root / "detections" / f"{name}.parquet")
            rows.append({"ahrs": tier, **params, "roll_mae_deg": s["roll_mae_deg"], "pitch_mae_deg": s["pitch_mae_deg"],
                         "mask_error_pct": s["mask_error_pct"], "auc_hlw": s["auc_hlw"],
                         "valid_frames": s["valid_frames"], "frames": s["frames"],
                         "ms_per_frame": 1000.0 * float(np.median(det.runtime_s))})  # fmt: skip
            if progress:
                progress(f"sweep {tier}", k + 1, len(points))
    table = pd.DataFrame(rows)
    table["error_deg"] = 0.5 * (table.roll_mae_deg + table.pitch_mae_deg)
    table["pareto"] = False
    for tier in sweep.ahrs:
        sel = table.ahrs == tier
        table.loc[sel, "pareto"] = pareto_front(table[sel].ms_per_frame.to_numpy(), table[sel].error_deg.to_numpy())
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / f"{sweep.name}.csv", table.to_csv(index=False, float_format="%.6g"))
    atomic_write_bytes(out_dir / f"{sweep.name}.png", plot_front(table, sweep))
    return table


def plot_front(table: pd.DataFrame, sweep: Sweep) -> bytes:
    tiers = list(dict.fromkeys(table.ahrs))
    fig, ax = plt.subplots(1, len(tiers), figsize=(6 * len(tiers), 4.2), constrained_layout=True, squeeze=False)
    keys = sorted(sweep.grid)
    for a, tier in zip(ax[0], tiers, strict=True):
        t = table[table.ahrs == tier]
        a.scatter(t.ms_per_frame, t.error_deg, s=18, color="0.6", label="grid point")
        f = t[t.pareto].sort_values("ms_per_frame")
        a.plot(f.ms_per_frame, f.error_deg, "o-", color="C3", label="Pareto front")
        # Label the front's cheapest, most accurate and middle points only, so labels stay legible.
        for _, r in f.iloc[sorted({0, len(f) // 2, len(f) - 1})].iterrows():
            a.annotate(", ".join(f"{k}={r[k]:g}" for k in keys), (r.ms_per_frame, r.error_deg), fontsize=6,
                       xytext=(3, 3), textcoords="offset points")  # fmt: skip
        a.set(xscale="log", xlabel="median time per frame (ms)", ylabel="mean of roll and pitch MAE (deg)",
              title=f"{sweep.detector}, AHRS {tier}")  # fmt: skip
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    fig.suptitle(f"sweep {sweep.name}: what each extra candidate buys")
    return png_bytes(fig)
