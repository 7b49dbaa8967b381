"""Reliability of a confidence (``Detector.confidence``: the detection's ``score`` is the probability
that it is right): confidence bins of width 0.1, each with its count, mean confidence and share of
right detections, and the expected calibration error (ECE), the count-weighted mean of
``|share right - mean confidence|`` over the bins.

A detection is right when its line is within ``RIGHT_DEG`` of the truth's angle and its Hesse
distance within ``RIGHT_HEIGHT_SHARE`` of the image height (``detector.base``; errors as
``benchmark.published_metrics`` computes them). Taken over valid detections on frames whose
true horizon is visible.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.detector.base import RIGHT_DEG, RIGHT_HEIGHT_SHARE

BINS = 10
RELIABILITY_COLUMNS = ("bin_lo", "bin_hi", "count", "mean_confidence", "share_right")


def is_right(angle_err_deg, hesse_err_share) -> np.ndarray:
    """Whether each detection is right: angle error (deg) <= ``RIGHT_DEG`` and Hesse error (share of
    the image height) <= ``RIGHT_HEIGHT_SHARE``; NaN is not right."""
    a = np.asarray(angle_err_deg, float)
    h = np.asarray(hesse_err_share, float)
    with np.errstate(invalid="ignore"):
        return (a <= RIGHT_DEG) & (h <= RIGHT_HEIGHT_SHARE)


def judged(scores: pd.DataFrame) -> pd.Series:
    """Per row of a score table: a valid detection on a frame whose horizon is visible and shown by
    the picture (``seen``; every visible frame where the table has no such column), the rows a
    confidence is judged on, as every other error is."""
    seen = scores["seen"].astype(bool) if "seen" in scores else True
    return scores["visible"].astype(bool) & seen & scores["valid"].astype(bool)


def confidence_rows(scores: pd.DataFrame, detections: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The confidences (the detections' ``score``) and whether each is right, over the valid
    detections on visible, seen frames of a score table (:func:`judged`;
    ``benchmark.published_metrics.PUBLIC_COLUMNS``)."""
    m = scores.merge(detections[["frame", "camera", "score"]], on=["frame", "camera"], how="left")
    m = m[judged(m)]
    return m["score"].to_numpy(float), is_right(m["angle_err_deg"], m["hesse_err_share"])


def reliability_table(confidence, right, bins: int = BINS) -> pd.DataFrame:
    """One row per confidence bin ``[k / bins, (k + 1) / bins)`` (the last one closed at 1): its
    bounds, count, mean confidence and share right (NaN for an empty bin).

    ``confidence``: values in [0, 1]; anything else (NaN included) is refused, naming the value.
    """
    c = np.asarray(confidence, float).ravel()
    r = np.asarray(right, bool).ravel()
    if c.shape != r.shape:
        raise ValueError(f"confidence ({c.size}) and right ({r.size}) must have one value each per detection")
    bad = ~((c >= 0.0) & (c <= 1.0))
    if bad.any():
        raise InvalidParameterError("score (confidence)", float(c[bad][0]), "must be in [0, 1] for a confidence")
    k = np.minimum(np.floor(c * bins).astype(int), bins - 1)
    rows = []
    for b in range(bins):
        sel = k == b
        n = int(sel.sum())
        rows.append({
            "bin_lo": b / bins, "bin_hi": (b + 1) / bins, "count": n,
            "mean_confidence": float(c[sel].mean()) if n else math.nan,
            "share_right": float(r[sel].mean()) if n else math.nan,
        })  # fmt: skip
    return pd.DataFrame(rows, columns=list(RELIABILITY_COLUMNS))


def expected_calibration_error(table: pd.DataFrame) -> float:
    """The count-weighted mean of ``|share_right - mean_confidence|`` over the bins of a
    :func:`reliability_table`; NaN when it holds no detection."""
    t = table[table["count"] > 0]
    n = t["count"].to_numpy(float)
    if not n.sum():
        return math.nan
    gap = np.abs(t["share_right"].to_numpy(float) - t["mean_confidence"].to_numpy(float))
    return float(np.sum(n * gap) / n.sum())
