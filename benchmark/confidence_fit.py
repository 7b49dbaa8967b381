"""The ``robust`` detector's confidence refitted on a suite: the logistic regression

    right ~ sigmoid(confidence_bias + confidence_mass mass + confidence_agree agree + confidence_gain gain)

by maximum likelihood over the valid detections on visible, seen frames of every sequence of the suite
and each of its ``robust`` entries. ``mass``, ``agree`` and ``gain`` are the detection table's
columns that ``robust`` writes (``detector.robust``); ``right`` is ``benchmark.reliability.is_right``
of the score table's public errors (``angle_err_deg``, ``hesse_err_share``). The objective is the
negative log-likelihood summed over the detections plus :data:`L2` times the squared weights (not
the bias): negligible beside the data, yet a feature that separates the frames perfectly still
gets a finite weight.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from horizon_bench.benchmark.leaderboard import with_public_errors
from horizon_bench.benchmark.reliability import expected_calibration_error, is_right, judged, reliability_table
from horizon_bench.benchmark.suite import DEFAULT_DATA, load_suite, sequence_dir
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.tables import detections_path, read_detections, read_scores, scores_path
from horizon_bench.scenes.sequence import read_sequence
from scipy.optimize import minimize
from scipy.special import expit, log_expit

DETECTOR = "robust"
FEATURES = ("mass", "agree", "gain")  # the detection table's columns the confidence weighs
COEFFICIENTS = ("confidence_bias", "confidence_mass", "confidence_agree", "confidence_gain")  # RobustParams' names
L2 = 1e-3
MIN_FRAMES = 10


def fit_logistic(features: np.ndarray, right: np.ndarray, l2: float = L2) -> np.ndarray:
    """(bias, weights...) maximizing the log-likelihood of ``right`` (bool, n) under
    ``sigmoid(bias + features @ weights)`` (features: n x k) less ``l2`` times the squared weights."""
    x = np.asarray(features, float)
    y = np.asarray(right, bool).astype(float)
    if x.ndim != 2 or x.shape[0] != y.shape[0]:
        raise ValueError(f"features {x.shape} and right {y.shape} must have one row per detection")
    a = np.hstack([np.ones((len(x), 1)), x])

    shrink = l2 / max(1, len(y))  # the objective divided by n: the same optimum, better scaled

    def loss(c: np.ndarray) -> tuple[float, np.ndarray]:
        z = a @ c
        # log p = log_expit(z), log (1 - p) = log_expit(-z): stable at any z.
        nll = -np.mean(y * log_expit(z) + (1.0 - y) * log_expit(-z))
        grad = a.T @ (expit(z) - y) / len(y)
        grad[1:] += 2.0 * shrink * c[1:]
        return float(nll + shrink * np.sum(c[1:] ** 2)), grad

    res = minimize(loss, np.zeros(a.shape[1]), jac=True, method="L-BFGS-B")
    if not res.success:
        raise HorizonBenchError(f"the confidence fit did not converge: {res.message}")
    return res.x


def confidence_table(suite_path: str | Path, data: Path = DEFAULT_DATA) -> pd.DataFrame:
    """One row per valid ``robust`` detection on a visible, seen frame of the suite: ``sequence``,
    ``detector`` (the entry's label), ``frame``, ``camera``, the features, ``score`` (the confidence
    the detector gave) and ``right``."""
    suite, _ = load_suite(suite_path)
    entries = [d for d in suite.detectors if d.detector == DETECTOR]
    if not entries:
        raise HorizonBenchError(f"{suite_path}: the suite runs no {DETECTOR!r} detector")
    parts = []
    for entry in suite.sequences:
        root = sequence_dir(data, entry)
        seq = read_sequence(root)
        for d in entries:
            path = detections_path(root, d.label)
            det = read_detections(path)
            missing = [c for c in FEATURES if c not in det]
            if missing:
                raise HorizonBenchError(
                    f"{path}: no column {missing[0]!r}; detect again with the current {DETECTOR} detector"
                )
            scores = with_public_errors(seq, read_scores(scores_path(root, d.label)), det)
            m = scores.merge(det[["frame", "camera", "score", *FEATURES]], on=["frame", "camera"], how="left")
            m = m[judged(m)]
            parts.append(pd.DataFrame({
                "sequence": entry.key, "detector": d.label, "frame": m["frame"].to_numpy(),
                "camera": m["camera"].to_numpy(), **{c: m[c].to_numpy(float) for c in FEATURES},
                "score": m["score"].to_numpy(float), "right": is_right(m["angle_err_deg"], m["hesse_err_share"]),
            }))  # fmt: skip
    return pd.concat(parts, ignore_index=True)


def fit_confidence(suite_path: str | Path, data: Path = DEFAULT_DATA) -> dict[str, Any]:
    """The confidence's coefficients fitted on the suite at ``suite_path`` (sequences under ``data``),
    named as ``RobustParams`` names them, with ``frames`` (the detections fitted), ``right`` (how many
    were right), ``skipped`` (valid rows without finite features) and the expected calibration error
    of the detections' own confidence (``ece_before``) and of the refitted one on the same frames
    (``ece_after``, in-sample)."""
    table = confidence_table(suite_path, data)
    x = table[list(FEATURES)].to_numpy(float)
    ok = np.isfinite(x).all(axis=1) & np.isfinite(table["score"].to_numpy(float))
    x, right, score = x[ok], table["right"].to_numpy(bool)[ok], table["score"].to_numpy(float)[ok]
    if len(right) < MIN_FRAMES or right.all() or not right.any():
        raise HorizonBenchError(
            f"{suite_path}: {len(right)} valid {DETECTOR} detections on visible, seen frames, {int(right.sum())} right:"
            f" a fit needs at least {MIN_FRAMES}, with both right and wrong ones"
        )
    coef = fit_logistic(x, right)
    after = expit(coef[0] + x @ coef[1:])
    out: dict[str, Any] = {name: float(v) for name, v in zip(COEFFICIENTS, coef, strict=True)}
    out.update({
        "frames": len(right), "right": int(right.sum()), "skipped": int((~ok).sum()),
        "ece_before": expected_calibration_error(reliability_table(score, right)),
        "ece_after": expected_calibration_error(reliability_table(after, right)),
        "detectors": sorted(set(table["detector"])), "sequences": sorted(set(table["sequence"])),
    })  # fmt: skip
    return out


def log_loss(coefficients: dict[str, float], features: np.ndarray, right: np.ndarray) -> float:
    """The mean negative log-likelihood of ``right`` under the confidence with ``coefficients``
    (named as :data:`COEFFICIENTS`); a check of a fit against other coefficients."""
    c = np.array([coefficients[k] for k in COEFFICIENTS])
    z = c[0] + np.asarray(features, float) @ c[1:]
    y = np.asarray(right, bool)
    return float(-np.mean(np.where(y, log_expit(z), log_expit(-z)))) if len(y) else math.nan
