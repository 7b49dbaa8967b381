"""``horizon-bench generate``: a sequence directory from a spec."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import (
    WAIT,
    WAIT_TIMEOUT,
    Look,
    Renderer,
    Tier,
    lock_wait,
    out_folder_option,
    scheduler_option,
    workers_option,
)
from horizon_bench.benchmark.cli.progress import progress_updates
from horizon_bench.benchmark.cli.reports import report_visibility
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.tasks import scheduler_address
from horizon_bench.render.settings import MAX_SAMPLES
from horizon_bench.scenes.presets import preset_names
from horizon_bench.scenes.spec import load_spec, parse_resolution, with_overrides
from rich.console import Console


def generate(
    spec: str = typer.Argument(..., help=f"A spec TOML file, or a preset: {', '.join(preset_names())}."),
    out: Path = out_folder_option(..., "The sequence directory to write."),
    frames: int | None = typer.Option(None, "--frames", min=1, help="Use only the first N frames."),
    resolution: str | None = typer.Option(None, "--resolution", help="Resample every camera to WxH pixels, same lens."),
    ahrs: Tier | None = typer.Option(None, "--ahrs", help="Override the spec's AHRS tier."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Override the spec's seed."),
    look: Look | None = typer.Option(
        None,
        "--look",
        help="Give the spec a named look's camera, sky and land: "
        "'clean' (raw linear mono sensor, flat fields) or 'realistic' (the defaults).",
    ),
    labels_only: bool = typer.Option(False, "--labels-only", help="Write sequence.json and frames.parquet, no images."),
    renderer: Renderer = typer.Option(Renderer("blender"), "--renderer", help="Which renderer draws the images."),
    workers: int = workers_option("Render processes"),
    scheduler: str | None = scheduler_option("Render"),
    samples: int = typer.Option(4, "--samples", min=1, max=MAX_SAMPLES, help="Path-tracing samples per pixel."),
    denoise: bool = typer.Option(False, "--denoise/--no-denoise", help="Denoise renders (OpenImageDenoise)."),
    chunk_frames: int = typer.Option(40, "--chunk-frames", min=1, help="Frames per worker process (bounds memory)."),
    exr: bool = typer.Option(False, "--exr", help="Also write a float EXR per image: linear RGB, Y, mask, depth."),
    restart: bool = typer.Option(
        False, "--restart", help="Remove this sequence's images, masks and tables first and render afresh."
    ),
    wait: bool = WAIT,
    wait_timeout: float | None = WAIT_TIMEOUT,
) -> None:
    """Generate a labelled sequence: images, sky masks and exact labels for every frame and camera.

    Labels are the true attitude and position, the AHRS prior and the exact horizon; the sky
    masks come from the renderer (rays that hit nothing).

    The same spec and seed give identical files. Rerun an interrupted generation and it renders
    only what is missing (files that exist and match their checksums are kept). A directory
    holding another spec's sequence is refused rather than overwritten.
    """
    from horizon_bench.benchmark.suite import make_sequence
    from horizon_bench.render.dataset import RenderJob

    if labels_only and exr:
        raise HorizonBenchError(
            "--exr cannot be combined with --labels-only: --labels-only writes no images, so no EXR; drop one of them"
        )
    s = with_overrides(load_spec(spec), frames=frames, resolution=parse_resolution(resolution) if resolution else None,
                       ahrs_tier=ahrs.value if ahrs else None, seed=seed,
                       look=look.value if look else None)  # fmt: skip
    quality = {"samples": samples, "denoise": denoise}
    job = None if labels_only else RenderJob(renderer.value, workers, chunk_frames, exr, quality,
                                             scheduler=scheduler_address(scheduler))  # fmt: skip
    con = Console(stderr=True)
    with progress_updates("items") as progress:
        res = make_sequence(out, s, job, restart, lock_wait(wait, wait_timeout), progress,
                            lambda gone: con.print(f"{out}: removed {', '.join(gone)} (--restart)"))  # fmt: skip
    if res.made:
        visible = res.seq.frames.visible.mean()
        con.print(f"{out}: {s.frames} frames x {len(s.rig.cameras)} camera(s), horizon visible in {visible:.0%}")
    if job is None:
        if not res.made:
            con.print(f"{out}: already holds this sequence ({s.frames} frames); nothing to do")
    elif not res.pending:
        con.print(f"{out}: every image is rendered and matches its checksum; nothing to do")
    else:
        con.print(f"{out}: rendered {res.rendered} image(s) with {res.renderer['name']} {res.renderer['version']}")
        report_visibility(out, con)
