"""``horizon-bench appearance``: how a sequence's pictures look, beside real aerial footage."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import json_option
from horizon_bench.benchmark.cli.progress import progress_updates
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.core.jsontext import json_text
from rich.console import Console
from rich.table import Table

# The table's rows: the five statistics (with a band), then the others.
LABELS = {
    "michelson": "michelson", "sky_cov": "sky_cov", "sky_grad": "sky_grad", "sky_clipped": "sky_clipped",
    "ground_edges": "ground_edges", "ground_cov": "ground_cov", "sky_level": "sky level",
    "ground_level": "ground level", "horizon_width_px": "horizon width px",
}  # fmt: skip


def appearance(
    seqs: list[Path] = typer.Argument(..., metavar="SEQ", help="Sequence directories (rendered or imported)."),
    frames: int | None = typer.Option(
        None, "--frames", min=1, help="Measure a sample of at most N frames, evenly spaced (default: all)."
    ),
    as_json: bool = json_option(" with every sequence's statistics"),
    montage_png: Path | None = typer.Option(
        None, "--montage", metavar="PNG", help="Also write a picture of the SEQs, one row each in the order given."
    ),
    tiles: int | None = typer.Option(
        None, "--tiles", help="Frames in each row of --montage, evenly spaced (1 to 16; default 4)."
    ),
) -> None:
    """Measure the appearance statistics of issue #21 on every frame with an image and a sky mask.

    Per frame, with the true sky mask eroded by 3 px and the frame's luminance: michelson (sky
    against ground contrast), sky_cov (sky std / mean), sky_grad (sky brightness from its top
    third to its lowest tenth of rows, over its mean), sky_clipped (share of sky at 98 % of full
    scale or more), ground_edges (Canny edges per ground pixel after a 1 px blur); and ground_cov,
    the sky's and ground's levels and the horizon's edge width. Prints medians over the images that
    show a horizon (all of them where none does) and their 10-90 % range, per camera when there
    are several, and marks each of the five medians inside or outside the 10-90 % range of real
    footage (benchmark/appearance.py). Never fails on it.

    --montage PNG first writes a picture of the sequences (benchmark/montage.py): per SEQ a row of
    --tiles frames, evenly spaced, from the first camera; each tile the frame's luminance at full
    scale (not stretched), centre-cropped to 4:3 and resized to 320 x 240; the directory's name above.
    """
    from horizon_bench.benchmark.appearance import report
    from horizon_bench.benchmark.montage import montage

    if montage_png is None and tiles is not None:
        raise InvalidParameterError("--tiles", tiles, "needs --montage PNG (the picture it lays out)")
    if montage_png is not None:
        # to stderr, so that --json's output stays one JSON document; echo: a long path is not wrapped
        typer.echo(f"montage written to {montage(seqs, 4 if tiles is None else tiles, montage_png)}", err=True)

    with progress_updates("images") as progress:
        result = report(seqs, frames, progress)
    if as_json:
        typer.echo(json_text(result))
        return
    for seq in result["sequences"]:
        # as wide as its cells (about 30 characters a camera), not cut to a narrow terminal
        Console(width=max(Console().width, 44 + 30 * len(seq["cameras"]))).print(_table(seq, result))


def _f(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}"


def _table(seq: dict, result: dict) -> Table:
    t = Table(title=f"{seq['sequence']}: appearance{' (open water)' if seq['open_water'] else ''}")
    n = seq["cameras"][0]["frames"]
    t.caption = (
        f"medians over {n} frame(s) that show a horizon and their 10-90 % range; in/out: the median against"
        " real footage's 10-90 % range; levels in full scale; horizon width: 10-90 % of its edge"
    )
    t.add_column("statistic", no_wrap=True)
    t.add_column("real footage", justify="right", no_wrap=True)
    for cam in seq["cameras"]:
        t.add_column(f"{cam['camera']}: median (10-90 %)", justify="right", no_wrap=True)
    for stat, label in LABELS.items():
        band = result["band"].get(stat, "")
        if stat == "ground_edges" and seq["open_water"]:
            band = result["water_ground_edges"]
        cells = []
        for cam in seq["cameras"]:
            mark = {True: " in", False: " [bold red]out[/]", None: ""}[cam["in_band"].get(stat)]
            cells.append(f"{_f(cam[stat])} ({_f(cam[f'{stat}_p10'])}-{_f(cam[f'{stat}_p90'])}){mark}")
        t.add_row(label, band, *cells)
    return t
