"""What every kind of sweep shares: the pydantic base of its file, distinct swept lists, the grid
expansion, the Pareto front and the reading of a published sweep table (their progress is counted
by ``core.progress.Ticks``)."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pandas as pd
from horizon_bench.core.errors import HorizonBenchError
from pydantic import AfterValidator, BaseModel, ConfigDict, Field

DEFAULT_OUT = Path("results/sweeps")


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


class SweepModel(BaseModel):
    """Base of every table of a sweep file: unknown keys are refused, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class SweepFile(SweepModel):
    """Base of a sweep file of every kind: its name (that of its CSV and PNG) and description."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")]
    description: str = ""


def grid_points(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Every combination of one value per key of ``grid`` (key -> values), keys in ``grid``'s
    order, the last key varying fastest."""
    keys = list(grid)
    return [dict(zip(keys, values, strict=True)) for values in itertools.product(*(grid[k] for k in keys))]


def pareto_front(*objectives: np.ndarray | pd.Series) -> np.ndarray:
    """Booleans: the points (one value per objective array, all minimized) that no other point
    beats, i.e. is no worse in every objective and better in one; a NaN keeps a point off."""
    v = np.column_stack([np.asarray(o, dtype=float) for o in objectives])
    ok = np.isfinite(v).all(axis=1)
    others = v[ok]
    front = np.zeros(len(v), dtype=bool)
    for i in np.flatnonzero(ok):
        front[i] = not ((others <= v[i]).all(axis=1) & (others < v[i]).any(axis=1)).any()
    return front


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


def markdown_table(t: pd.DataFrame) -> list[str]:
    """The lines of a Markdown table of ``t``'s strings, header and rule first."""
    lines = ["| " + " | ".join(t.columns) + " |", "|" + "---|" * len(t.columns)]
    return lines + ["| " + " | ".join(row) + " |" for row in t.itertuples(index=False)]
