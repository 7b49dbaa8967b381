"""``horizon-bench bench``: performance measured side by side in one run, with the machine named.

The benchmarks are in ``benchmark.perf``; the hardware ones (``fxp``, ``fpga``) print from
``cli.bench_hardware``."""

from __future__ import annotations

from pathlib import Path

import typer
from horizon_bench.benchmark.cli import bench_hardware
from horizon_bench.benchmark.cli.bench_detect import print_detect_speed
from horizon_bench.benchmark.cli.bench_render import print_render_quality, print_render_speed
from horizon_bench.benchmark.cli.options import (
    json_option,
    look_list,
    out_file_option,
    renderer_names,
)
from horizon_bench.benchmark.cli.samples import sample_counts, samples_per_renderer
from horizon_bench.core.jsontext import json_text
from horizon_bench.render.base import REGISTRY
from horizon_bench.scenes.spec import LOOKS
from rich.console import Console

app = typer.Typer(
    help="Measure speed on this machine (figures are ratios measured side by side).", no_args_is_help=True
)
RENDERERS = ", ".join(REGISTRY)


@app.command("detect")
def bench_detect(
    repeats: int = typer.Option(300, "--repeats", min=5, help="Timed runs per measurement (the median is reported)."),
    sequence: Path | None = typer.Option(
        None, "--sequence", help="A rendered sequence directory: both detectors timed on its images too."
    ),
    as_json: bool = json_option(),
) -> None:
    """Gradient sampling at the paper's parameters on a 1928x1208 frame, on one core: with native
    distortion, without, beside it the full-frame cv2.remap that undistortion would need, and
    robust at its defaults on the same frames; each datapath's operations per frame."""
    from horizon_bench.benchmark.perf.detect import detect_speed

    result = detect_speed(repeats, sequence)
    if as_json:
        typer.echo(json_text(result))
        return
    print_detect_speed(result)


@app.command("render")
def bench_render(
    presets: list[str] = typer.Option([], "--preset", help="Presets to time (repeatable; default: all)."),
    resolution: str = typer.Option("1280x960", "--resolution", help="WxH of every camera."),
    frames: int = typer.Option(2, "--frames", min=1, help="Frames timed per preset (after a warm-up frame)."),
    samples: str = typer.Option(
        "4",
        "--samples",
        help="Samples per pixel: one count (the generate default is 4), or one per renderer, "
        "like blender=4,mitsuba=2 to compare them at equal noise (bench quality measures it).",
    ),
    renderers: str = typer.Option(
        "blender", "--renderer", help=f"Comma-separated renderers ({RENDERERS}) timed side by side."
    ),
    workers: int = typer.Option(
        1, "--workers", min=1, max=64, help="Render processes (a local Dask cluster when more than 1, as generate's)."
    ),
    looks: str = typer.Option(
        "", "--look", help=f"Comma-separated looks ({', '.join(LOOKS)}) timed side by side, the first the baseline."
    ),
    as_json: bool = json_option(),
) -> None:
    """Seconds per rendered image for each preset at the default quality, on this machine.

    Each preset renders ``frames + 1`` frames of its first camera in one worker process per
    renderer; the first frame (scene build, first-render start-up) is reported separately from
    the rest, and Mitsuba's one-off sky bake (cached per sequence) apart from both. With
    ``--look clean,realistic`` each preset is timed in each look in this one run, with the ratio
    of its seconds per frame to the first look's. With ``--workers N`` the frames are split over
    N processes that share the cores, and seconds per frame are the run's throughput after every
    process's warm-up frame.
    """
    from horizon_bench.benchmark.perf.render import render_speed

    names = renderer_names(renderers)
    look_names = look_list(looks)
    counts = samples_per_renderer(samples, names)
    result = render_speed(presets, resolution, frames, counts, names, look_names, workers)
    if as_json:
        typer.echo(json_text(result))
        return
    print_render_speed(result, names, look_names)


@app.command("quality")
def bench_quality(
    preset: str = typer.Option("paper-plains", "--preset", help="Preset to render."),
    samples: str = typer.Option("1,4,16,64", "--samples", help="Comma-separated counts; the last is the reference."),
    resolution: str = typer.Option("1280x960", "--resolution", help="WxH."),
    renderer: str = typer.Option(
        "blender", "--renderer", help=f"Comma-separated renderers ({RENDERERS}), each against its own reference."
    ),
    out: str = out_file_option("render-quality.png", "Figure to write (PNG)."),
    as_json: bool = json_option(),
) -> None:
    """What the sample count costs: one frame rendered at several sample counts, crops side by
    side around the horizon, seconds per frame and the noise against the last (reference) count.

    The noise is the rms difference of the final 16-bit images (sensor included, whose noise is
    the same draw at every count) to the reference, in full-scale units, over the whole image and
    on the ground alone (the sky mask's complement), where path-tracing noise lives."""
    from horizon_bench.benchmark.perf.quality import render_quality

    counts = sample_counts(samples)
    result = render_quality(preset, counts, resolution, renderer_names(renderer), out)
    if as_json:
        typer.echo(json_text(result))
        return
    print_render_quality(result, counts, out)


@app.command("score")
def bench_score(
    frames: int = typer.Option(3650, "--frames", min=1, help="Frames of two cameras (3,650 x 2 = the paper's 7,300)."),
    as_json: bool = json_option(),
) -> None:
    """Time scoring 7,300 frame-camera pairs (the paper's test size) from their detections, one core.

    The sequence is paper-plains' labels (1280x960, analytic truth); the detections are the AHRS
    prior. Building them is not timed; scoring and summarizing is.
    """
    from horizon_bench.benchmark.perf.score import score_speed

    result = score_speed(frames)
    if as_json:
        typer.echo(json_text(result))
        return
    Console().print(
        f"scored {result['pairs']} frame-camera pairs in {result['score_s']:.2f} s on {result['machine']['cpu']}"
        f" (setup, not timed: {result['setup_s']:.1f} s)"
    )


app.command("fxp")(bench_hardware.bench_fxp)
app.command("fpga")(bench_hardware.bench_fpga)
