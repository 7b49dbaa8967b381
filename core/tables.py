"""The sequence directory's Parquet tables, one typed reader and writer each: ``frames.parquet``,
``detections/NAME.parquet`` and ``scores/NAME.parquet`` (docs/design.md, "The sequence directory").

Each table has a schema: the columns it must have, each of a kind (integer, number, boolean,
text) and whether it may hold missing values, plus columns that are optional but checked when
present. Readers and writers check it, so a malformed, truncated or foreign file, or a writer
that forgets a column, is refused with one line naming the file and the column. Other columns
may be added freely. Writes are atomic (a temporary file, then a rename).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from horizon_bench.core.errors import SequenceError
from horizon_bench.core.files import atomic_write_bytes

Kind = Literal["integer", "number", "boolean", "text"]


class TableError(SequenceError):
    """A sequence table that cannot be read, or lacks a column, or holds one of the wrong kind."""


class RowValueError(TableError):
    """A table of the right columns with a row whose values break its schema (``finite_when``)."""


@dataclass(frozen=True)
class Column:
    """A column of a table: its name, its kind and whether it may hold missing values."""

    name: str
    kind: Kind
    nullable: bool = False


def _is_kind(t: pa.DataType, kind: Kind) -> bool:
    if pa.types.is_dictionary(t):  # categorical columns: the kind of their values
        t = t.value_type
    if kind == "integer":
        return pa.types.is_integer(t)
    if kind == "number":  # NaN marks a missing number, so every numeric column may hold one
        return pa.types.is_integer(t) or pa.types.is_floating(t)
    if kind == "boolean":
        return pa.types.is_boolean(t)
    return pa.types.is_string(t) or pa.types.is_large_string(t) or pa.types.is_string_view(t)


@dataclass(frozen=True)
class TableSchema:
    """The columns a table must have (``required``), those checked only when present, the
    columns whose values name a row (``key``: no two rows may share them), and ``finite_when``:
    a boolean column and the number columns that must be finite on each row where it is true."""

    what: str
    required: tuple[Column, ...]
    optional: tuple[Column, ...] = ()
    key: tuple[str, ...] = ("frame", "camera")
    finite_when: tuple[str, tuple[str, ...]] | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.required)

    def check(self, table: pa.Table, where: str | Path) -> None:
        """Raise :class:`TableError` naming ``where`` and the first column that breaks the schema."""
        missing = [c.name for c in self.required if c.name not in table.column_names]
        if missing:
            raise TableError(f"{where}: not a {self.what} table, missing column(s) {', '.join(missing)}")
        for col in self.required + tuple(c for c in self.optional if c.name in table.column_names):
            t = table.schema.field(col.name).type
            if pa.types.is_null(t):  # every value missing
                if col.nullable or table.num_rows == 0:
                    continue
                raise TableError(f"{where}: column '{col.name}' of the {self.what} table holds no values")
            if not _is_kind(t, col.kind):
                raise TableError(f"{where}: column '{col.name}' of the {self.what} table is {t}, must be {col.kind}")
            if not col.nullable and col.kind != "number" and table.column(col.name).null_count:
                raise TableError(f"{where}: column '{col.name}' of the {self.what} table has missing values")

    def row_name(self, row: pd.Series) -> str:
        """A row as its key names it in a message: ``frame 3, camera cam0``."""
        return ", ".join(f"{k} {row[k]}" for k in self.key)

    def check_key(self, df: pd.DataFrame, where: str | Path) -> None:
        """Raise :class:`TableError` naming ``where`` and the first row whose key another row repeats
        (a duplicated row would be counted twice)."""
        twice = df.duplicated(list(self.key), keep=False)
        if twice.any():
            shared = self.row_name(df[twice].iloc[0])
            raise TableError(
                f"{where}: {shared} appears more than once in the {self.what} table ({int(twice.sum())} rows"
                f" share their {' and '.join(self.key)}); each must appear once"
            )

    def check_rows(self, df: pd.DataFrame, where: str | Path) -> None:
        """Raise :class:`RowValueError` naming ``where``, the first row and the column where
        ``finite_when``'s flag is true and a value it requires is NaN or infinite."""
        if self.finite_when is None:
            return
        flag, cols = self.finite_when
        on = df[flag].to_numpy(dtype=bool, na_value=False)
        for col in cols:
            bad = on & ~np.isfinite(df[col].to_numpy(dtype=float, na_value=np.nan))
            if bad.any():
                first = df[bad].iloc[0]
                shared = self.row_name(first)
                raise RowValueError(
                    f"{where}: row {shared} is {flag} but its '{col}' is {float(first[col])!r}, not a finite number"
                    f" ({int(bad.sum())} such row(s)); a {flag} row of the {self.what} table needs finite"
                    f" {', '.join(cols)}"
                )


def _numbers(*names: str) -> tuple[Column, ...]:
    return tuple(Column(n, "number") for n in names)


FRAMES = TableSchema(
    "frames",
    (
        Column("frame", "integer"),
        Column("camera", "text"),
        *_numbers("t_s"),
        Column("image", "text", nullable=True),  # null until rendered
        Column("mask", "text", nullable=True),
        *_numbers("yaw_deg", "pitch_deg", "roll_deg", "ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg", "altitude_m"),
        Column("visible", "boolean"),
        *_numbers("gt_nx", "gt_ny", "gt_d", "gt_roll_deg", "gt_pitch_deg", "sky_fraction"),
    ),
    # exposure_ev: the EV each rendered item was exposed at (fixed, metered or lagged; NaN until rendered).
    (Column("image_sha256", "text", nullable=True), Column("labelled", "boolean"), *_numbers("dip_deg", "exposure_ev")),
)
DETECTIONS = TableSchema(
    "detections",
    (
        Column("frame", "integer"),
        Column("camera", "text"),
        Column("valid", "boolean"),
        *_numbers("nx", "ny", "d", "roll_deg", "pitch_deg", "score", "runtime_s"),
    ),
    (Column("polyline_px", "text"), Column("image_sha256", "text", nullable=True)),
    # A valid detection is a line: NaN there is a broken table or detector, never "no horizon".
    finite_when=("valid", ("nx", "ny", "d", "roll_deg", "pitch_deg")),
)
SCORES = TableSchema(
    "scores",
    (
        Column("frame", "integer"),
        Column("camera", "text"),
        Column("visible", "boolean"),
        Column("seen", "boolean"),
        Column("valid", "boolean"),
        *_numbers("roll_err_deg", "pitch_err_deg", "hlw_error", "center_err_px", "mask_error_pct"),
        *_numbers("att_roll_err_deg", "att_pitch_err_deg"),
    ),
)


# The picture check's columns of frames.parquet (``render.visibility.Visibility.to_row``): one
# list, here, because the journal's replay (``core.journal``) fills them in below the renderers.
VISIBILITY_COLUMNS = (
    "horizon_contrast", "edge_offset_px", "horizon_noise", "horizon_step", "horizon_seen",
    # The visible skyline of the sky mask (``scenes.skyline``): its line (normalized coordinates),
    # how far it stands above the geometric horizon (px, + above) and the step found along it.
    "skyline_nx", "skyline_ny", "skyline_d", "skyline_above_px", "skyline_median_px", "skyline_below_px",
    "skyline_offset_px", "skyline_step",
    # The step's offset in the stored code values, where the tone curve moves it (not judged).
    "coded_offset_px",
    # The sun's glare and bloom on the horizon, in units of the frame's median sky (NaN: no glare).
    "horizon_glare",
)  # fmt: skip


def frames_path(root: str | Path) -> Path:
    """``SEQ/frames.parquet``."""
    return Path(root) / "frames.parquet"


def detections_path(root: str | Path, name: str) -> Path:
    """``SEQ/detections/NAME.parquet``."""
    return Path(root) / "detections" / f"{name}.parquet"


def scores_path(root: str | Path, name: str) -> Path:
    """``SEQ/scores/NAME.parquet``."""
    return Path(root) / "scores" / f"{name}.parquet"


def _first_line(exc: BaseException) -> str:
    return f"{(str(exc).splitlines() or [type(exc).__name__])[0]:.160}"


def read_checked(path: str | Path, schema: TableSchema) -> pd.DataFrame:
    """A Parquet table checked against ``schema``; anything else is one :class:`TableError` line."""
    p = Path(path)
    if not p.is_file():
        raise TableError(f"{p}: no such {schema.what} table")
    try:
        table = pq.read_table(p)
    except (OSError, ValueError, pa.ArrowException) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise TableError(f"{p}: not a readable Parquet table ({_first_line(exc)})") from None
    schema.check(table, p)
    df = table.to_pandas()
    schema.check_key(df, p)
    schema.check_rows(df, p)
    return df


def write_checked(path: str | Path, df: pd.DataFrame, schema: TableSchema) -> Path:
    """``df`` as Parquet, atomically, after checking it against ``schema`` (a bad table writes nothing)."""
    try:
        table = pa.Table.from_pandas(df, preserve_index=False)
    except (pa.ArrowException, ValueError, TypeError) as exc:  # a column of mixed Python objects
        raise TableError(f"{path}: cannot be stored as a {schema.what} table ({_first_line(exc)})") from None
    schema.check(table, path)
    schema.check_key(df, path)
    schema.check_rows(df, path)
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="snappy")  # what pandas' to_parquet writes
    return atomic_write_bytes(path, buf.getvalue())


def read_frames(path: str | Path) -> pd.DataFrame:
    """``frames.parquet``: one row per frame and camera (:data:`FRAMES`)."""
    return read_checked(path, FRAMES)


def write_frames(path: str | Path, df: pd.DataFrame) -> Path:
    """Write ``frames.parquet`` (:data:`FRAMES`), atomically."""
    return write_checked(path, df, FRAMES)


def read_detections(path: str | Path) -> pd.DataFrame:
    """``detections/NAME.parquet``: a detector's row per frame and camera (:data:`DETECTIONS`)."""
    return read_checked(path, DETECTIONS)


def write_detections(path: str | Path, df: pd.DataFrame) -> Path:
    """Write a detection table (:data:`DETECTIONS`), atomically."""
    return write_checked(path, df, DETECTIONS)


def read_scores(path: str | Path) -> pd.DataFrame:
    """``scores/NAME.parquet``: per-frame errors of one detection table (:data:`SCORES`)."""
    return read_checked(path, SCORES)


def write_scores(path: str | Path, df: pd.DataFrame) -> Path:
    """Write a score table (:data:`SCORES`), atomically."""
    return write_checked(path, df, SCORES)
