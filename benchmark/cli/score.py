"""``horizon-bench score``: errors of every detection against the truth."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import WAIT, WAIT_TIMEOUT, json_option, lock_wait
from horizon_bench.core.jsontext import json_text
from horizon_bench.core.names import check_name
from rich.console import Console
from rich.table import Table

COLUMNS = ("detector", "valid", "roll deg", "pitch deg", "mask %", "AUC HLW", "<=1 deg", "att roll", "att pitch")
# The public horizon benchmark (angle / Hesse distance, pass) and horizon / no horizon (TP FN FP TN).
PUBLIC = ("detector", "pass", "angle mean", "angle median", "Hesse px", "TP", "FN", "FP", "TN", "ECE")


def fmt(x, digits: int = 2, pct: bool = False) -> str:
    """``x`` with ``digits`` decimals, or as a percentage; "-" for a missing or NaN value."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{100 * x:.1f}%" if pct else f"{x:.{digits}f}"


def score(
    seq: Path = typer.Argument(..., help="A sequence directory with detections."),
    detector: list[str] = typer.Option([], "--detector", help="Detection name(s) to score (default: all)."),
    as_json: bool = json_option(": the summary per detector"),
    wait: bool = WAIT,
    wait_timeout: float | None = WAIT_TIMEOUT,
) -> None:
    """Score detections: roll, pitch and mask errors, HLW AUC, success rates, jitter, attitude errors.

    Writes SEQ/scores/NAME.parquet (one row of errors per frame and camera) and NAME.json.
    """
    from horizon_bench.benchmark.scoring import score_sequence

    for n in detector:
        check_name("--detector", n)
    results = score_sequence(seq, detector or None, lock_wait(wait, wait_timeout))
    if as_json:
        typer.echo(json_text({"sequence": str(seq), "detectors": results}))
        return
    t = Table(title=f"{seq}: mean absolute errors over frames with a visible horizon")
    for col in COLUMNS:
        t.add_column(col, justify="left" if col == "detector" else "right")
    for name, s in results.items():
        t.add_row(
            name,
            f"{s['valid_frames']}/{s['frames']}",
            fmt(s["roll_mae_deg"]),
            fmt(s["pitch_mae_deg"]),
            fmt(s["mask_error_pct"]),
            fmt(s["auc_hlw"], 3),
            fmt(s["success_1deg"], pct=True),
            fmt(s["att_roll_mae_deg"]),
            fmt(s["att_pitch_mae_deg"]),
        )
    Console().print(t)
    Console().print(public_table(results))
    for name, s in results.items():
        if isinstance(s.get("hardware"), dict):  # a fixed-point configuration's cost (detector.fpga.rtl.cost)
            from horizon_bench.detector.fpga.rtl.cost import summary_line

            Console().print(f"{name} hardware: {summary_line(s['hardware'])}", soft_wrap=True)


def public_table(results: dict) -> Table:
    """The public horizon benchmark's scores, the horizon / no horizon counts and, for a detector
    whose score is a confidence, its expected calibration error, a row per detector."""
    t = Table(title="horizon benchmark: angle (deg) and Hesse distance errors; horizon / no horizon over all frames")
    for col in PUBLIC:
        t.add_column(col, justify="left" if col == "detector" else "right")
    for name, s in results.items():
        counts = [str(s.get(k, "-")) for k in ("horizon_tp", "horizon_fn", "horizon_fp", "horizon_tn")]
        ece = s["reliability"]["ece"] if isinstance(s.get("reliability"), dict) else None
        t.add_row(
            name,
            fmt(s.get("public_pass_rate"), pct=True),
            fmt(s.get("public_angle_mean_deg")),
            fmt(s.get("public_angle_median_deg")),
            fmt(s.get("public_hesse_mean_px")),
            *counts,
            fmt(ece, 3),
        )
    return t
