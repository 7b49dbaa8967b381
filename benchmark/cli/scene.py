"""``horizon-bench scene``: check a spec, and summarize and plot what it flies."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import out_file_option
from horizon_bench.scenes.presets import preset_names
from horizon_bench.scenes.spec import SequenceSpec, load_spec
from rich.console import Console
from rich.table import Table

app = typer.Typer(help="Validate and inspect sequence specs (TOML files or preset names).", no_args_is_help=True)
SPEC_HELP = f"A spec TOML file, or a preset: {', '.join(preset_names())}."


@app.command("validate")
def validate(spec: str = typer.Argument(..., help=SPEC_HELP)) -> None:
    """Check a spec; on an error, name the field, its value and the allowed range."""
    s = load_spec(spec)
    typer.echo(f"{spec}: valid ({s.frames} frames, {len(s.rig.cameras)} camera(s), {s.duration_s:.1f} s)")


def _summary(s: SequenceSpec) -> Table:
    from horizon_bench.scenes import ahrs_model  # start-up: it loads scipy (the ahrs package)

    tier = ahrs_model.resolve(s.ahrs)
    t = Table(title=f"{s.name}: {s.description}" if s.description else s.name, show_header=False)
    t.add_row("frames", f"{s.frames} at {s.frame_rate_hz:g} Hz ({s.duration_s:.1f} s), seed {s.seed}")
    t.add_row(
        "world", f"{s.world.earth} earth" + (f", R = {s.world.radius_m:.0f} m" if s.world.earth == "spherical" else "")
    )
    t.add_row(
        "terrain", f"{s.terrain.kind}, relief {s.terrain.relief_height_m:g} m over {s.terrain.relief_scale_m:g} m"
    )
    t.add_row(
        "sky",
        f"sun elevation {s.sky.sun_elevation_deg:g} deg, azimuth {s.sky.sun_azimuth_deg:g} deg,"
        f" visibility {s.sky.haze_visibility_km:g} km, clouds {s.sky.cloud_cover:.0%}",
    )
    for c in s.rig.cameras:
        cam = c.camera()
        h, v, _ = cam.fov_deg()
        t.add_row(
            f"camera {c.name}",
            f"{cam.width}x{cam.height}, {h:.1f} x {v:.1f} deg, k1 {cam.k1:+g} k2 {cam.k2:+g},"
            f" mount yaw {c.mount.yaw_deg:g} pitch {c.mount.pitch_deg:g} roll {c.mount.roll_deg:g}",
        )
    f = s.flight
    t.add_row(
        "flight", f"{f.altitude_m:g} m, {f.speed_mps:g} m/s, {len(f.segments)} segment(s), IMU {f.imu_rate_hz:g} Hz"
    )
    t.add_row(
        "AHRS",
        f"tier {s.ahrs.tier}, {s.ahrs.model} model"
        + (f" ({s.ahrs.filter})" if s.ahrs.model == "filter" else "")
        + f"; bias roll {tier.roll.bias_deg:g} pitch {tier.pitch.bias_deg:g} yaw {tier.yaw.bias_deg:g} deg,"
        f" latency {tier.latency_s * 1000:g} ms",
    )
    return t


@app.command("show")
def show(
    spec: str = typer.Argument(..., help=SPEC_HELP),
    out: Path | None = out_file_option(None, "Where to write the flight plot (PNG); default NAME-flight.png."),
) -> None:
    """Print a summary of a spec and plot its flight: ground track, altitude, true and AHRS roll and pitch."""
    from horizon_bench.benchmark.plots.flight import show_flight

    s = load_spec(spec)
    con = Console()
    con.print(_summary(s))
    fl = show_flight(s, out or Path(f"{s.name}-flight.png"))
    f = fl.frames
    con.print(
        f"roll {f.roll_deg.min():+.1f}..{f.roll_deg.max():+.1f} deg,"
        f" pitch {f.pitch_deg.min():+.1f}..{f.pitch_deg.max():+.1f} deg,"
        f" altitude {f.altitude_m.min():.0f}..{f.altitude_m.max():.0f} m;"
        f" AHRS mean absolute error roll {fl.roll_mae_deg:.2f} deg, pitch {fl.pitch_mae_deg:.2f} deg"
    )
    con.print(f"flight plot written to {fl.plot}")
