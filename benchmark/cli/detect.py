"""``horizon-bench detect`` and ``horizon-bench show``."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import typer
from rich.console import Console

from benchmark.cli.progress import progress_bar
from benchmark.images import write_png
from detector.base import available, make_detector
from detector.prior import ahrs_prior
from detector.runner import read_image, run_on_sequence
from scenes.attitude import Attitude, camera_down
from scenes.errors import HorizonBenchError
from scenes.horizon import true_horizon
from scenes.horizon_curve import DistortedLine
from scenes.sequence import read_sequence


def detect(
    seq: Path = typer.Argument(..., help="A sequence directory."),
    detector: str = typer.Option("gradient-sampling", "--detector", help=f"One of: {', '.join(available())}."),
    param: list[str] = typer.Option([], "--param", help="Detector parameter KEY=VALUE (repeatable)."),
    name: str | None = typer.Option(None, "--name", help="Output name (default: the detector's name)."),
) -> None:
    """Run a detector on every frame and camera; writes SEQ/detections/NAME.parquet (resumable)."""
    s = read_sequence(seq)
    det = make_detector(detector, param)
    con = Console(stderr=True)
    with progress_bar("images") as bar:
        task = bar.add_task(detector, total=len(s.frames))
        res = run_on_sequence(s, det, name, progress=lambda n: bar.advance(task, n))
    if res.up_to_date:
        con.print(f"{res.path}: up to date ({res.rows} rows, same detector and parameters)")
        return
    table = pd.read_parquet(res.path)
    resumed = f", {res.skipped} resumed from an interrupted run" if res.skipped else ""
    con.print(
        f"{res.path}: {res.rows} rows{resumed}; valid {table.valid.mean():.1%},"
        f" median {1000 * table.runtime_s.median():.3f} ms per image"
    )


COLORS = {"truth": (255, 128, 0), "ahrs": (0, 0, 255), "detected": (255, 255, 0)}  # BGR: blue, red, cyan


def _draw(img: np.ndarray, pieces, color, thickness: int) -> None:
    for p in pieces:
        cv2.polylines(img, [np.round(p).astype(np.int32).reshape(-1, 1, 2)], False, color, thickness, cv2.LINE_AA)


def show(
    seq: Path = typer.Argument(..., help="A sequence directory."),
    frame: int = typer.Argument(..., help="Frame number."),
    camera: str = typer.Option("cam0", "--camera", help="Camera name."),
    detector: str = typer.Option("gradient-sampling", "--detector", help="Whose detection to draw."),
    out: Path | None = typer.Option(None, "--out", help="PNG to write (default SEQ/show-FRAME-CAMERA.png)."),
) -> None:
    """Draw a frame with the true (blue), AHRS (red) and detected (cyan) horizons, as the paper's Figure 16.

    The detection is read from SEQ/detections/DETECTOR.parquet when there, else computed now.
    """
    s = read_sequence(seq)
    rows = s.frames[(s.frames.frame == frame) & (s.frames.camera == camera)]
    if rows.empty:
        raise HorizonBenchError(f"{seq}: no frame {frame} for camera {camera}")
    row = rows.iloc[0]
    if pd.isna(row["image"]):
        raise HorizonBenchError(f"{seq}: frame {frame} has no image (labels-only sequence?)")
    cal = s.calibration(camera)
    cam = cal.camera
    raw = read_image(s, row["image"])
    scale = 255.0 / (65535.0 if raw.dtype == np.uint16 else 255.0)
    canvas = cv2.cvtColor(np.clip(raw * scale, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    thick = max(1, round(cam.width / 640))
    g = camera_down(Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg), s.true_mount(camera))
    dip = np.radians(row.get("dip_deg", 0.0) or 0.0)
    _draw(canvas, true_horizon(cam, g, float(dip)).polyline_px, COLORS["truth"], thick)
    prior = ahrs_prior(cal, row.ahrs_yaw_deg, row.ahrs_pitch_deg, row.ahrs_roll_deg)
    if prior.valid:
        _draw(canvas, DistortedLine.from_line(cam, prior.line).polyline(), COLORS["ahrs"], thick)
    det_path = s.root / "detections" / f"{detector}.parquet"
    if det_path.is_file():
        d = pd.read_parquet(det_path)
        d = d[(d.frame == frame) & (d.camera == camera)]
        pieces = [np.array(p) for p in json.loads(d.iloc[0].polyline_px)] if len(d) and d.iloc[0].valid else []
    else:
        from detector.base import FrameInput

        det = make_detector(detector).run(raw, FrameInput(cal, row.ahrs_yaw_deg, row.ahrs_pitch_deg, row.ahrs_roll_deg))
        pieces = det.polyline_px if det.valid else []
    _draw(canvas, pieces, COLORS["detected"], max(1, thick - 1))
    path = out or s.root / f"show-{frame:05d}-{camera}.png"
    write_png(path, canvas)
    Console().print(f"{path}: true (blue), AHRS (red), {detector} (cyan){'' if pieces else ' - no detection'}")
