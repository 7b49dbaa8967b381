"""``horizon-bench horizon``: the exact horizon for one attitude."""

from __future__ import annotations

import math
from enum import StrEnum
from pathlib import Path

import typer
from horizon_bench.core.files import require_folder_of
from horizon_bench.core.images import write_png
from horizon_bench.core.jsontext import json_text
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.calibration import load_calibration
from horizon_bench.scenes.horizon import EARTH_KINDS, EARTH_RADIUS_M, Earth, sky_mask, true_horizon
from rich.console import Console

EarthChoice = StrEnum("EarthChoice", [(k, k) for k in EARTH_KINDS])


def horizon(
    calib: Path = typer.Option(..., "--calib", help="Calibration file (OpenCV YAML, or TOML/JSON camera form)."),
    yaw: float = typer.Option(..., "--yaw", help="Aircraft yaw, degrees."),
    pitch: float = typer.Option(..., "--pitch", help="Aircraft pitch, degrees (nose up positive)."),
    roll: float = typer.Option(..., "--roll", help="Aircraft roll, degrees (right wing down positive)."),
    altitude: float | None = typer.Option(
        None, "--altitude", help="Height above ground, metres (needed for a spherical earth)."
    ),
    earth: EarthChoice = typer.Option(EarthChoice("flat"), "--earth", help="Ground model."),
    radius: float = typer.Option(EARTH_RADIUS_M, "--radius", help="Earth radius, metres (spherical earth)."),
    refraction: float = typer.Option(0.0, "--refraction", help="Refraction coefficient, 0 to 0.9 (spherical earth)."),
    camera: str | None = typer.Option(None, "--camera", help="Camera name, for a file with several."),
    as_json: bool = typer.Option(
        False, "--json", help="Print one JSON object: the line, roll, pitch, visibility and the pixel polyline."
    ),
    mask: Path | None = typer.Option(None, "--mask", help="Write the true sky mask here (PNG, 255 = sky, 0 = ground)."),
) -> None:
    """The true horizon for an aircraft attitude, as seen by a calibrated camera.

    The line is ``nx x + ny y = d`` in undistorted normalized coordinates (normal towards the
    ground); its roll is atan2(nx, ny) and its pitch atan(d). The distorted curve is given as
    pixel polylines, one per piece inside the image.
    """
    if mask is not None:
        require_folder_of(mask, "--mask")  # before the work, and no folder is made for it
    cal = load_calibration(calib, camera)
    att = Attitude(yaw, pitch, roll)
    world = Earth(earth.value, radius, refraction)
    dip = world.dip_rad(altitude)
    g = camera_down(att, cal.mount)
    truth = true_horizon(cal.camera, g, dip)
    if mask is not None:
        write_png(mask, sky_mask(cal.camera, g, dip))
    line = truth.line
    result = {
        "camera": cal.name,
        "yaw_deg": att.yaw_deg,
        "pitch_deg_aircraft": att.pitch_deg,
        "roll_deg_aircraft": att.roll_deg,
        "earth": world.kind,
        "altitude_m": altitude,
        "dip_deg": math.degrees(dip),
        "nx": line.nx if line else None,
        "ny": line.ny if line else None,
        "d": line.d if line else None,
        "roll_deg": line.roll_deg if line else None,
        "pitch_deg": line.pitch_deg if line else None,
        "visible": truth.visible,
        "polyline_px": [p.round(4).tolist() for p in truth.polyline_px],
        "mask": str(mask) if mask else None,
    }
    if as_json:
        typer.echo(json_text(result))
        return
    con = Console()
    if line is None:
        con.print("no horizon line: the camera looks straight up or down, or the spherical horizon is out of view")
    else:
        con.print(f"line      nx {line.nx:+.6f}  ny {line.ny:+.6f}  d {line.d:+.6f} (undistorted normalized)")
        con.print(
            f"roll      {line.roll_deg:+.4f} deg   pitch {line.pitch_deg:+.4f} deg   dip {math.degrees(dip):.4f} deg"
        )
    con.print(
        f"visible   {'yes' if truth.visible else 'no'}"
        + (f", {len(truth.polyline_px)} piece(s) in the image" if truth.visible else "")
    )
    for piece in truth.polyline_px:
        con.print(
            f"curve     from ({piece[0, 0]:.1f}, {piece[0, 1]:.1f}) to ({piece[-1, 0]:.1f}, {piece[-1, 1]:.1f}) px,"
            f" {len(piece)} points"
        )
    if mask is not None:
        con.print(f"mask      written to {mask}")
