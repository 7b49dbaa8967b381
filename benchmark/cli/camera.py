"""``horizon-bench camera``: check a calibration."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from horizon_bench.core.jsontext import json_text
from horizon_bench.scenes import distortion
from horizon_bench.scenes.calibration import load_calibration
from rich.console import Console
from rich.table import Table

app = typer.Typer(help="Inspect camera calibrations.", no_args_is_help=True)


@app.command("check")
def check(
    calib: Path = typer.Argument(..., help="OpenCV FileStorage YAML, or the project's TOML/JSON camera form."),
    camera: str | None = typer.Option(None, "--camera", help="Camera name, for a file with several."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
) -> None:
    """Validate a calibration: field of view, corner radius, and where (if anywhere) the distortion folds.

    A calibration whose k1/k2 distortion folds inside the image (so that it cannot be inverted)
    is refused with the radius where it folds.
    """
    cal = load_calibration(calib, camera)
    cam = cal.camera
    hfov, vfov, dfov = cam.fov_deg()
    r_corner = cam.corner_radius()
    r_fold = distortion.fold_radius(cam.k1, cam.k2)
    reach = distortion.max_distorted_radius(cam.k1, cam.k2)
    info = {
        "file": str(calib),
        "camera": cal.name,
        **cam.to_dict(),
        "mount": cal.mount.to_dict(),
        "hfov_deg": hfov,
        "vfov_deg": vfov,
        "dfov_deg": dfov,
        "corner_radius": r_corner,
        "corner_radius_undistorted": cam.undistorted_corner_radius(),
        "corner_radius_px": r_corner * math.sqrt(cam.fx * cam.fy),
        "fold_radius": r_fold if math.isfinite(r_fold) else None,
        "fold_radius_distorted": reach if math.isfinite(reach) else None,
        "fold_margin": (reach / r_corner - 1.0) if math.isfinite(reach) else None,
        "valid": True,
    }
    if as_json:
        typer.echo(json_text(info))
        return
    table = Table(title=f"{calib} ({cal.name}): valid", show_header=False)
    table.add_row("resolution", f"{cam.width} x {cam.height} px")
    table.add_row("focal length", f"fx {cam.fx:.3f}, fy {cam.fy:.3f} px")
    table.add_row("principal point", f"cx {cam.cx:.3f}, cy {cam.cy:.3f} px")
    table.add_row("distortion", f"k1 {cam.k1:+.6g}, k2 {cam.k2:+.6g}")
    table.add_row("mount", f"yaw {cal.mount.yaw_deg:g}, pitch {cal.mount.pitch_deg:g}, roll {cal.mount.roll_deg:g} deg")
    table.add_row("field of view", f"{hfov:.2f} h x {vfov:.2f} v, {dfov:.2f} diagonal deg")
    table.add_row(
        "corner radius",
        f"{r_corner:.4f} normalized ({info['corner_radius_px']:.1f} px),"
        f" undistorted {info['corner_radius_undistorted']:.4f}",
    )
    if math.isfinite(r_fold):
        fold = (
            f"at undistorted radius {r_fold:.4f} (distorted {reach:.4f}, {info['fold_margin']:.0%} beyond the corner)"
        )
    else:
        fold = "never (1 + 3 k1 r^2 + 5 k2 r^4 > 0 for every r)"
    table.add_row("distortion folds", fold)
    Console().print(table)
