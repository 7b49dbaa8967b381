"""What can be scored without truth: how often a detector answers, how much its answer jumps from
frame to frame, and how far it lies from the other detectors' answers on the same frames.

Used for frames without a true horizon (``visible`` false: an imported recording without labels,
or the unlabelled frames of one with some).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from horizon_bench.scenes.lines import wrap_deg


def _jitter(rows: pd.DataFrame, col: str) -> float:
    """Mean absolute change of ``col`` (degrees) between consecutive frames of a camera, both valid."""
    parts = []
    for _, g in rows.sort_values("frame").groupby("camera"):
        v = np.where(g.valid.to_numpy(bool), g[col].to_numpy(float), np.nan)
        consecutive = np.diff(g.frame.to_numpy()) == 1
        d = np.abs(wrap_deg(np.diff(v)))[consecutive]
        parts.append(d[np.isfinite(d)])
    d = np.concatenate(parts) if parts else np.empty(0)
    return float(d.mean()) if d.size else math.nan


def unlabelled_summary(frames: pd.DataFrame, name: str, tables: dict[str, pd.DataFrame]) -> dict:
    """Validity, jitter and agreement of detection table ``name`` over the rows of ``frames``.

    ``tables``: every finished detection table of the sequence by name (``name`` among them).
    Agreement with another table: mean absolute difference of roll and pitch (degrees, wrapped)
    over the frames where both are valid.
    """
    keys = frames[["frame", "camera"]]
    mine = keys.merge(tables[name], on=["frame", "camera"], how="left")
    mine["valid"] = mine["valid"].fillna(False).astype(bool)
    n = len(mine)
    out: dict = {
        "frames": n,
        "valid_frames": int(mine.valid.sum()),
        "validity_rate": float(mine.valid.mean()) if n else math.nan,
        "roll_jitter_deg": _jitter(mine, "roll_deg"),
        "pitch_jitter_deg": _jitter(mine, "pitch_deg"),
        "agreement": {},
    }
    for other, table in sorted(tables.items()):
        if other == name:
            continue
        both = mine.merge(table, on=["frame", "camera"], how="inner", suffixes=("", "_o"))
        both = both[both.valid & both.valid_o.fillna(False).astype(bool)]
        roll = np.abs(wrap_deg(both.roll_deg.to_numpy(float) - both.roll_deg_o.to_numpy(float)))
        pitch = np.abs(both.pitch_deg.to_numpy(float) - both.pitch_deg_o.to_numpy(float))
        out["agreement"][other] = {
            "frames": len(both),
            "roll_mad_deg": float(np.mean(roll)) if len(both) else math.nan,
            "pitch_mad_deg": float(np.mean(pitch)) if len(both) else math.nan,
        }
    return out
