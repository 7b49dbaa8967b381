"""Horizon / no horizon as a decision: the truth is frames.parquet's ``visible`` (the true horizon
inside the frame), the answer a detection's ``valid``.

``TP`` visible and valid, ``FN`` visible and not valid, ``FP`` not visible and valid, ``TN``
neither. Imported frames without a label (``labelled`` false, where the table has the column)
have no truth either way and are left out. Two rates: no-horizon frames answered invalid,
``TN / (TN + FP)``, and horizon frames answered invalid, ``FN / (TP + FN)``; NaN where a sequence
has no frame of the kind (many have no frame without a horizon).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

CONFUSION_KEYS = (
    "horizon_tp", "horizon_fn", "horizon_fp", "horizon_tn",
    "no_horizon_answered_invalid_rate", "horizon_answered_invalid_rate",
)  # fmt: skip


def confusion(scores: pd.DataFrame) -> dict[str, float]:
    """The counts and rates of :data:`CONFUSION_KEYS` over every labelled row of a score table
    (``visible``, ``valid``, and ``labelled`` where present)."""
    if "labelled" in scores:
        scores = scores[scores["labelled"].fillna(True).astype(bool)]
    truth = scores["visible"].astype(bool).to_numpy()
    answer = scores["valid"].astype(bool).to_numpy()
    tp, fn = int(np.sum(truth & answer)), int(np.sum(truth & ~answer))
    fp, tn = int(np.sum(~truth & answer)), int(np.sum(~truth & ~answer))
    return {
        "horizon_tp": tp,
        "horizon_fn": fn,
        "horizon_fp": fp,
        "horizon_tn": tn,
        "no_horizon_answered_invalid_rate": tn / (tn + fp) if tn + fp else math.nan,
        "horizon_answered_invalid_rate": fn / (tp + fn) if tp + fn else math.nan,
    }
