"""``horizon-bench calibrate-confidence``: the ``robust`` detector's confidence refitted on a suite."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import data_option, json_option
from horizon_bench.core.jsontext import json_text
from rich.console import Console


def calibrate_confidence(
    suite: Path = typer.Argument(..., help="A suite TOML file (results/suites/) that runs the robust detector."),
    data: Path = data_option("the suite's"),
    as_json: bool = json_option(),
) -> None:
    """Fit the robust detector's confidence coefficients (confidence_bias, _mass, _agree, _gain) by
    maximum likelihood on the suite's scored detections: whether each valid detection on a visible,
    seen frame is right, against its mass, agree and gain. Prints them as detector parameters."""
    from horizon_bench.benchmark.confidence_fit import COEFFICIENTS, fit_confidence

    result = fit_confidence(suite, data)
    if as_json:
        typer.echo(json_text(result))
        return
    con = Console()
    con.print(f"{result['frames']} detections ({result['right']} right) of {', '.join(result['detectors'])}"
              f" on {len(result['sequences'])} sequences; ECE {result['ece_before']:.3f} before,"
              f" {result['ece_after']:.3f} after (on the same frames)")  # fmt: skip
    for name in COEFFICIENTS:
        con.print(f"{name} = {result[name]:.4f}")
