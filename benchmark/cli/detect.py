"""``horizon-bench detect`` and ``horizon-bench show``."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import DETECTORS_HELP, WAIT, WAIT_TIMEOUT, lock_wait, out_file_option
from horizon_bench.benchmark.cli.progress import progress_updates
from horizon_bench.core.names import check_name
from horizon_bench.core.progress import Ticks
from horizon_bench.detector.base import make_detector
from rich.console import Console


def detect(
    seq: Path = typer.Argument(..., help="A sequence directory."),
    detector: str = typer.Option("gradient-sampling", "--detector", help=DETECTORS_HELP),
    param: list[str] = typer.Option([], "--param", help="Detector parameter KEY=VALUE (repeatable)."),
    name: str | None = typer.Option(None, "--name", help="Output name (default: the detector's name)."),
    wait: bool = WAIT,
    wait_timeout: float | None = WAIT_TIMEOUT,
) -> None:
    """Run a detector on every frame and camera; writes SEQ/detections/NAME.parquet (resumable)."""
    from horizon_bench.core.tables import read_detections
    from horizon_bench.detector.runner import run_on_sequence
    from horizon_bench.scenes.sequence import read_sequence

    if name is not None:
        check_name("--name", name)
    det = make_detector(detector, param)
    total = len(read_sequence(seq).frames)  # for the bar; and a clear refusal of what is not a sequence
    with progress_updates("images") as progress:  # the bar appears once the lock is held and work starts
        res = run_on_sequence(seq, det, name, Ticks(progress, detector, total), wait=lock_wait(wait, wait_timeout))
    con = Console(stderr=True)
    unrendered = f"; {res.missing_images} row(s) have no image yet (invalid)" if res.missing_images else ""
    if res.up_to_date:
        con.print(f"{res.path}: up to date ({res.rows} rows, same detector, parameters and images){unrendered}")
        return
    table = read_detections(res.path)
    reused = f", {res.skipped} reused (unchanged)" if res.skipped else ""
    con.print(
        f"{res.path}: {res.rows} rows{reused}; valid {table.valid.mean():.1%},"
        f" median {1000 * table.runtime_s.median():.3f} ms per image{unrendered}"
    )


def show(
    seq: Path = typer.Argument(..., help="A sequence directory."),
    frame: int = typer.Argument(..., help="Frame number."),
    camera: str = typer.Option("cam0", "--camera", help="Camera name."),
    detector: str = typer.Option("gradient-sampling", "--detector", help="Whose detection to draw."),
    out: Path | None = out_file_option(None, "PNG to write (default SEQ/show-FRAME-CAMERA.png)."),
) -> None:
    """Draw a frame with the true (blue), AHRS (red) and detected (cyan) horizons, as the paper's Figure 16.

    The detection is read from SEQ/detections/DETECTOR.parquet when there, else computed now.
    """
    from horizon_bench.benchmark.figures import frame_figure
    from horizon_bench.core.images import write_png
    from horizon_bench.scenes.sequence import read_sequence

    check_name("--detector", detector)
    s = read_sequence(seq)
    canvas, found = frame_figure(s, frame, camera, detector)
    path = out or s.root / f"show-{frame:05d}-{camera}.png"
    write_png(path, canvas)
    Console().print(f"{path}: true (blue), AHRS (red), {detector} (cyan){'' if found else ' - no detection'}")
