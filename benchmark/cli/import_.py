"""``horizon-bench import``: real footage and public horizon datasets as sequence directories."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="Import a flight recording or a public horizon dataset as a sequence directory.",
                  no_args_is_help=True)  # fmt: skip
SIM_HELP = "Draw an AHRS prior over the labels: their attitude plus the errors of this tier (those of generate --ahrs)."
SEED_HELP = "Seed of the simulated prior (default: a fixed one, recorded in sequence.json)."


def _report(out: Path) -> None:
    from horizon_bench.scenes.sequence import read_sequence

    seq = read_sequence(out)
    f = seq.frames
    labelled = int(f.visible.sum())
    ahrs = seq.meta["spec"]["ahrs"]
    prior = f", AHRS prior simulated ({ahrs['tier']}, seed {ahrs['seed']})" if ahrs.get("simulated") else ""
    typer.echo(
        f"imported {len(f)} frame(s) of {', '.join(seq.camera_names)} ({labelled} with truth,"
        f" truth: {seq.meta.get('truth')}{prior}) to {out}"
    )


def _sim(tier: str | None, seed: int | None):
    from horizon_bench.benchmark.importers.simulated_ahrs import from_options

    return from_options(tier, seed)


@app.command("flight")
def flight(
    out: Path = typer.Option(..., "--out", help="The sequence directory to create (must not exist)."),
    config: Path | None = typer.Option(None, "--config", help="A TOML naming several cameras (see the README)."),
    video: Path | None = typer.Option(None, "--video", help="A video file (read with OpenCV)."),
    images: Path | None = typer.Option(None, "--images", help="A folder of images, in name order."),
    frame_rate: float | None = typer.Option(None, "--frame-rate", help="Frames per second (overrides a video's)."),
    times: Path | None = typer.Option(None, "--times", help="CSV of image, t_s: each image's time (images)."),
    ahrs: Path | None = typer.Option(None, "--ahrs", help="The AHRS log: CSV with time, yaw, pitch, roll columns."),
    calib: Path | None = typer.Option(None, "--calib", help="Calibration: OpenCV YAML or the project's TOML/JSON."),
    camera: str | None = typer.Option(None, "--camera", help="Which camera of a calibration holding several."),
    name: str | None = typer.Option(None, "--name", help="The camera's name in the sequence (default: cam0)."),
    labels: Path | None = typer.Option(None, "--labels", help="Hand labels: two horizon points per frame (CSV)."),
    time_offset: float = typer.Option(0.0, "--time-offset", help="Log time (s) of the first frame."),
    ahrs_time: str | None = typer.Option(None, "--ahrs-time", help="The log's time column (default: guessed)."),
    ahrs_yaw: str | None = typer.Option(None, "--ahrs-yaw", help="The log's yaw column (default: guessed)."),
    ahrs_pitch: str | None = typer.Option(None, "--ahrs-pitch", help="The log's pitch column (default: guessed)."),
    ahrs_roll: str | None = typer.Option(None, "--ahrs-roll", help="The log's roll column (default: guessed)."),
    ahrs_units: str | None = typer.Option(None, "--ahrs-units", help="deg or rad (default: guessed)."),
    ahrs_time_unit: str | None = typer.Option(None, "--ahrs-time-unit", help="s, ms or us (default: s)."),
    simulated_ahrs: str | None = typer.Option(None, "--simulated-ahrs", help=SIM_HELP),
    seed: int | None = typer.Option(None, "--seed", help=SEED_HELP),
) -> None:
    """A flight recording with its AHRS log (or labels and a simulated prior): frames, attitude, calibration, labels."""
    from horizon_bench.benchmark.importers.ahrs_log import AhrsColumns
    from horizon_bench.benchmark.importers.flight import import_flight, sources_from_options

    columns = AhrsColumns(ahrs_time, ahrs_yaw, ahrs_pitch, ahrs_roll, ahrs_units, ahrs_time_unit)
    sources, log, columns = sources_from_options(config, ahrs, columns, calib, camera, name, video, images, frame_rate,
                                                 times, labels, time_offset, simulated_ahrs is not None)  # fmt: skip
    _report(import_flight(sources, log, columns, out, _sim(simulated_ahrs, seed)))


@app.command("hlw")
def hlw(
    root: Path = typer.Argument(..., help="The HLW folder (images/, split/, metadata.csv)."),
    out: Path = typer.Option(..., "--out", help="The sequence directory to create (must not exist)."),
    split: str = typer.Option("test", "--split", help="A split of split/*.txt, or 'all'."),
    hfov_deg: float = typer.Option(60.0, "--hfov-deg", help="Nominal horizontal field of view (HLW has no camera)."),
    limit: int | None = typer.Option(None, "--limit", min=1, help="Import only the first N images."),
    simulated_ahrs: str | None = typer.Option(None, "--simulated-ahrs", help=SIM_HELP),
    seed: int | None = typer.Option(None, "--seed", help=SEED_HELP),
) -> None:
    """Horizon Lines in the Wild: images with their left and right horizon points."""
    from horizon_bench.benchmark.importers.hlw import import_hlw

    _report(import_hlw(root, out, None if split == "all" else split, hfov_deg, limit, _sim(simulated_ahrs, seed)))


@app.command("kitti-horizon")
def kitti_horizon(
    root: Path = typer.Argument(..., help="The processed KITTI-horizon folder (DATE/DRIVE/%06d.pkl)."),
    date: str = typer.Option(..., "--date", help="Recording date, e.g. 2011_09_26."),
    drive: str = typer.Option(..., "--drive", help="Drive number, e.g. 0011."),
    out: Path = typer.Option(..., "--out", help="The sequence directory to create (must not exist)."),
    scale: float | None = typer.Option(None, "--scale", help="Image scale of the processing (default 0.5)."),
    simulated_ahrs: str | None = typer.Option(None, "--simulated-ahrs", help=SIM_HELP),
    seed: int | None = typer.Option(None, "--seed", help=SEED_HELP),
) -> None:
    """KITTI-horizon: per-frame horizon line and camera of one KITTI drive."""
    from horizon_bench.benchmark.importers.kitti_horizon import import_kitti_horizon

    _report(import_kitti_horizon(root, date, drive, out, scale, _sim(simulated_ahrs, seed)))


@app.command("smd")
def smd(
    video: Path = typer.Argument(..., help="An SMD video (.avi)."),
    gt: Path = typer.Option(..., "--gt", help="Its horizon truth, NAME_HorizonGT.mat."),
    out: Path = typer.Option(..., "--out", help="The sequence directory to create (must not exist)."),
    hfov_deg: float = typer.Option(60.0, "--hfov-deg", help="Nominal horizontal field of view (SMD has no camera)."),
    simulated_ahrs: str | None = typer.Option(None, "--simulated-ahrs", help=SIM_HELP),
    seed: int | None = typer.Option(None, "--seed", help=SEED_HELP),
) -> None:
    """Singapore Maritime Dataset: a video with its per-frame horizon position and angle."""
    from horizon_bench.benchmark.importers.smd import import_smd

    _report(import_smd(video, gt, out, hfov_deg, _sim(simulated_ahrs, seed)))


@app.command("horizon-uav")
def horizon_uav(
    root: Path = typer.Argument(..., help="The folder: images/, label.csv (filename, slope, offset), masks/sky/."),
    out: Path = typer.Option(..., "--out", help="The sequence directory to create (must not exist)."),
    hfov_deg: float = typer.Option(60.0, "--hfov-deg", help="Nominal horizontal field of view (no camera given)."),
    limit: int | None = typer.Option(None, "--limit", min=1, help="Import only the first N labelled images."),
    simulated_ahrs: str | None = typer.Option(None, "--simulated-ahrs", help=SIM_HELP),
    seed: int | None = typer.Option(None, "--seed", help=SEED_HELP),
) -> None:
    """Horizon-UAV: real UAV frames with hand-drawn sky masks and a horizon line (slope, offset)."""
    from horizon_bench.benchmark.importers.horizon_uav import import_horizon_uav

    _report(import_horizon_uav(root, out, hfov_deg, limit, _sim(simulated_ahrs, seed)))
