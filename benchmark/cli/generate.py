"""``horizon-bench generate``: a sequence directory from a spec."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer
from horizon_bench.benchmark.cli.progress import progress_bar
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.locking import sequence_lock
from horizon_bench.core.tasks import SCHEDULER_ENV, scheduler_address
from horizon_bench.render.settings import MAX_SAMPLES
from horizon_bench.scenes.presets import preset_names
from horizon_bench.scenes.spec import AHRS_TIERS, load_spec, parse_resolution, with_overrides
from rich.console import Console


class Renderer(StrEnum):
    blender = "blender"
    mitsuba = "mitsuba"
    analytic = "analytic"


# The choices of --ahrs: the tier names defined in scenes.spec.
Tier = StrEnum("Tier", [(t.replace("-", "_"), t) for t in AHRS_TIERS])


def generate(
    spec: str = typer.Argument(..., help=f"A spec TOML file, or a preset: {', '.join(preset_names())}."),
    out: Path = typer.Option(..., "--out", help="The sequence directory to write."),
    frames: int | None = typer.Option(None, "--frames", min=1, help="Use only the first N frames."),
    resolution: str | None = typer.Option(None, "--resolution", help="Resample every camera to WxH pixels, same lens."),
    ahrs: Tier | None = typer.Option(None, "--ahrs", help="Override the spec's AHRS tier."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Override the spec's seed."),
    labels_only: bool = typer.Option(False, "--labels-only", help="Write sequence.json and frames.parquet, no images."),
    renderer: Renderer = typer.Option(Renderer.blender, "--renderer", help="Which renderer draws the images."),
    workers: int = typer.Option(1, "--workers", min=1, max=64, help="Render processes in parallel (local Dask)."),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        envvar=SCHEDULER_ENV,
        help="Render on the Dask cluster of this scheduler (tcp://HOST:PORT).",
    ),
    samples: int = typer.Option(4, "--samples", min=1, max=MAX_SAMPLES, help="Path-tracing samples per pixel."),
    denoise: bool = typer.Option(False, "--denoise/--no-denoise", help="Denoise renders (OpenImageDenoise)."),
    chunk_frames: int = typer.Option(40, "--chunk-frames", min=1, help="Frames per worker process (bounds memory)."),
    exr: bool = typer.Option(False, "--exr", help="Also write a float EXR per image: linear RGB, Y, mask, depth."),
    restart: bool = typer.Option(
        False, "--restart", help="Remove this sequence's images, masks and tables first and render afresh."
    ),
    wait: bool = typer.Option(False, "--wait", help="Wait for another run on --out to finish instead of refusing."),
) -> None:
    """Generate a labelled sequence: images, sky masks and exact labels for every frame and camera.

    Labels are the true attitude and position, the AHRS prior and the exact horizon; the sky
    masks come from the renderer (rays that hit nothing).

    The same spec and seed give identical files. Rerun an interrupted generation and it renders
    only what is missing (files that exist and match their checksums are kept). A directory
    holding another spec's sequence is refused rather than overwritten.
    """
    from horizon_bench.core.tasks import open_client
    from horizon_bench.render.create import create_or_open
    from horizon_bench.render.dataset import RenderJob, pending, render_pending
    from horizon_bench.render.settings import render_settings

    if labels_only and exr:
        raise HorizonBenchError(
            "--exr cannot be combined with --labels-only: --labels-only writes no images, so no EXR; drop one of them"
        )
    s = load_spec(spec)
    s = with_overrides(
        s,
        frames=frames,
        resolution=parse_resolution(resolution) if resolution else None,
        ahrs_tier=ahrs.value if ahrs else None,
        seed=seed,
    )
    con = Console(stderr=True)
    renderer_info = None if labels_only else _renderer_info(renderer)
    settings = None if labels_only else render_settings(renderer_info, samples, denoise, exr)
    address = None if labels_only else scheduler_address(scheduler)
    # Connect (or fail) before anything is written: an unreachable scheduler leaves --out as it was.
    with open_client(1, address) as client, sequence_lock(out, wait, "generate"):

        def removed(gone: list[str]) -> None:
            con.print(f"{out}: removed {', '.join(gone)} (--restart)")

        if (out / "sequence.json").is_file() and not restart:
            seq, made = create_or_open(out, s, renderer_info, settings)  # checks only: no bar
        else:
            with progress_bar("rows") as bar:
                task = bar.add_task("labels", total=s.frames * len(s.rig.cameras))
                seq, made = create_or_open(out, s, renderer_info, settings, restart=restart, removed=removed,
                                           progress=lambda n: bar.advance(task, n))  # fmt: skip
        if made:
            visible = seq.frames.visible.mean()
            con.print(f"{out}: {s.frames} frames x {len(s.rig.cameras)} camera(s), horizon visible in {visible:.0%}")
        if labels_only:
            if not made:
                con.print(f"{out}: already holds this sequence ({s.frames} frames); nothing to do")
            return
        todo = pending(out)
        if not todo:
            con.print(f"{out}: every image is rendered and matches its checksum; nothing to do")
            return
        job = RenderJob(renderer.value, workers, chunk_frames, exr, {"samples": samples, "denoise": denoise},
                        scheduler=address)  # fmt: skip
        with progress_bar("images") as bar:
            task = bar.add_task(f"render ({renderer.value})", total=len(todo))
            n = render_pending(out, job, progress=lambda k: bar.advance(task, k), todo=todo, client=client)
        con.print(f"{out}: rendered {n} image(s) with {renderer_info['name']} {renderer_info['version']}")
        report_visibility(out, con)


def report_visibility(out: Path, con: Console) -> None:
    """The picture check after a render: one line, and a loud warning when clear-air frames fail."""
    from horizon_bench.render import visibility
    from horizon_bench.scenes.sequence import read_sequence

    seq = read_sequence(out)
    r = visibility.summary(seq, seq.frames)
    con.print(
        f"{out}: horizon seen in {r['seen']}/{r['measured']} frame(s); median contrast {r['median_contrast']:.3f},"
        f" median edge offset {r['median_edge_offset_px']:+.2f} px (horizon-bench check {out})"
    )
    if r["failures"]:
        con.print(
            f"[bold red]WARNING[/]: {len(r['failures'])} clear-air frame(s) do not show their horizon at the label;"
            f" see  horizon-bench check {out}"
        )


def _renderer_info(renderer: Renderer) -> dict[str, str]:
    from horizon_bench.render.base import renderer_info

    return renderer_info(renderer.value)
