"""The render journal: every finished item, one fsynced JSON line, beside frames.parquet.

A render appends one line per item it finishes to ``SEQ/frames.journal.jsonl`` (append-only,
flushed and fsynced before the next item is taken) instead of rewriting the whole frame table
after every image; :func:`replay` folds the journal into frames.parquet (written atomically) and
only then removes it. A kill at any moment loses at most the item in flight: a torn last line
(the write a kill interrupted) is ignored, and a kill between the table's write and the
journal's removal leaves a journal whose replay changes nothing.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from horizon_bench.core.tables import VISIBILITY_COLUMNS, frames_path, read_frames, write_frames

JOURNAL_NAME = "frames.journal.jsonl"  # a render's finished items, not yet in frames.parquet
RESULT_COLUMNS = ("image", "mask", "image_sha256", "mask_sha256")


def journal_path(root: str | Path) -> Path:
    return Path(root) / JOURNAL_NAME


def read_journal(root: str | Path) -> list[dict[str, Any]]:
    """The journal's whole records, in the order written (a torn or unreadable line is skipped)."""
    path = journal_path(root)
    if not path.is_file():
        return []
    out = []
    for line in path.read_bytes().split(b"\n"):
        try:
            rec = json.loads(line)
        except ValueError:  # the line a kill cut short (or an empty one)
            continue
        if isinstance(rec, dict) and "frame" in rec and "camera" in rec:
            out.append(rec)
    return out


class Journal:
    """Appends finished items to the journal, each line flushed and fsynced."""

    def __init__(self, root: str | Path) -> None:
        path = journal_path(root)
        # A torn last line (a killed run) must not swallow the first line appended now.
        if path.is_file() and path.stat().st_size and not path.read_bytes().endswith(b"\n"):
            with open(path, "ab") as fh:
                fh.write(b"\n")
        self._fh = open(path, "a", encoding="utf-8")  # held for the run; closed by close()

    def append(self, results: Iterable[dict[str, Any]]) -> None:
        for r in results:
            self._fh.write(json.dumps(r, allow_nan=True, sort_keys=True, default=_plain) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def _plain(value: Any) -> Any:
    """A table's scalar as JSON can hold it (rows shared from a sibling's table carry numpy and pandas values)."""
    if value is pd.NA or value is pd.NaT:
        return None
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"a journal record cannot hold {type(value).__name__}")


def with_result_columns(frames: pd.DataFrame) -> pd.DataFrame:
    """frames.parquet with the columns a render fills in (files, checksums, picture check)."""
    frames = frames.copy()
    for col in (*RESULT_COLUMNS, "exr"):
        if col not in frames:
            frames[col] = pd.Series([None] * len(frames), dtype="string")
        else:
            frames[col] = frames[col].astype("string")
    for col in VISIBILITY_COLUMNS:
        if col not in frames:
            frames[col] = pd.Series(
                [pd.NA if col == "horizon_seen" else float("nan")] * len(frames),
                dtype="boolean" if col == "horizon_seen" else "float64",
            )
    if "exposure_ev" not in frames:
        frames["exposure_ev"] = float("nan")
    if "sky_fraction_analytic" not in frames:
        frames["sky_fraction_analytic"] = frames["sky_fraction"]
    return frames


class FrameTable:
    """frames.parquet in memory, with the render's results applied to it item by item."""

    def __init__(self, frames: pd.DataFrame) -> None:
        self.frames = with_result_columns(frames)
        self.index = {
            (int(f), str(c)): i for i, (f, c) in enumerate(zip(self.frames.frame, self.frames.camera, strict=True))
        }

    def apply(self, r: dict[str, Any]) -> None:
        """Record one item's result row (``render.protocol.ItemRecord.to_result``)."""
        i = self.index.get((int(r["frame"]), str(r["camera"])))
        if i is None:
            return  # an item of no row (a journal of another sequence's length): nothing to record
        for col in (*RESULT_COLUMNS, "exr"):
            if col in r:
                self.frames.loc[i, col] = r[col]
        # Per-pixel truth from the renderer: the share of rays that hit nothing.
        self.frames.loc[i, "sky_fraction"] = r["sky_fraction"]
        if r.get("exposure_ev") is not None:
            self.frames.loc[i, "exposure_ev"] = float(r["exposure_ev"])
        for col in VISIBILITY_COLUMNS:
            if col in r:
                self.frames.loc[i, col] = r[col]


def replay(root: str | Path) -> int:
    """Fold the journal of the sequence at ``root`` into frames.parquet; returns the items applied.

    The caller holds the sequence's lock. The table is written (atomically) before the journal
    goes, so a kill in between only repeats this replay next time.
    """
    records = read_journal(root)
    path = journal_path(root)
    if not records:
        path.unlink(missing_ok=True)
        return 0
    table = FrameTable(read_frames(frames_path(root)))
    for r in records:
        table.apply(r)
    write_frames(frames_path(root), table.frames)
    path.unlink()
    return len(records)
