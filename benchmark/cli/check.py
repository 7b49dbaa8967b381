"""``horizon-bench check``: does each picture show its horizon where its label puts it?"""

from __future__ import annotations

import math
from pathlib import Path

import typer
from horizon_bench.benchmark.cli.options import json_option
from horizon_bench.benchmark.cli.progress import progress_updates
from horizon_bench.core.jsontext import json_text
from rich.console import Console
from rich.table import Table


def check(
    seq: Path = typer.Argument(..., help="A rendered sequence directory."),
    remeasure_images: bool = typer.Option(
        False, "--remeasure", help="Measure every image anew (and store the result in frames.parquet)."
    ),
    as_json: bool = json_option(" with the summary"),
) -> None:
    """Measure, along the true horizon of every frame, the sky-to-ground step the image shows.

    Prints how many frames show their horizon (contrast clearly above the image's own noise), the
    median contrast (sky minus ground, full scale) and the median offset of the strongest step
    from the label (pixels, positive towards the ground). Frames in clear air (the haze lets at
    least 5% of the horizon's ground radiance through) must show it within 1 px of the label; if any does
    not, the check fails with exit status 1. Values come from frames.parquet, where rendering
    stores them; sequences without them are measured from their images. First every image and
    mask is checked against the SHA-256 frames.parquet records: a missing, replaced or truncated
    file is listed (one line each) and fails the check, and nothing is measured.
    """
    from horizon_bench.benchmark.checking import check_sequence

    with progress_updates("images") as progress:
        result = check_sequence(seq, remeasure_images, progress)
    if as_json:
        typer.echo(json_text({"sequence": str(seq), **result}))
    else:
        _print(seq, result)
    if result["failures"] or result["problems"]:
        raise typer.Exit(1)


def _f(x: float, digits: int = 3) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def _print(seq: Path, r: dict) -> None:
    con = Console()
    if r["problems"]:
        con.print(
            f"[bold red]FAILED[/]: {len(r['problems'])} file(s) are not what frames.parquet records;"
            " render them again (rerun  horizon-bench generate  on the sequence) or import it again:",
            soft_wrap=True,
        )
        for line in r["problems"]:
            con.print(f"  {line}", soft_wrap=True, markup=False, highlight=False)
        return
    if not r["images"]:
        con.print(
            f"{seq}: no images to check (a labels-only sequence): checked only that frames.parquet holds the"
            f" {r['rows']} rows sequence.json promises, each once, with finite labels, a finite time"
            f"{'' if r['imported'] else ' and altitude'} on every row, and an AHRS prior on every row or on none",
            soft_wrap=True,
        )
        return
    t = Table(title=f"{seq}: the horizon in the pictures")
    t.caption = "contrast, offset and noise are medians; offset > 0: the step lies below the label"
    columns = ("in frame", "measured", "seen", "seen at skyline", "clear air", "contrast", "offset px", "|offset| px",
               "noise")  # fmt: skip
    for col in columns:
        t.add_column(col, justify="right")
    t.add_row(
        str(r["horizon_in_frame"]), str(r["measured"]), str(r["seen"]), str(r["shown"] - r["seen"]),
        str(r["clear_air"]),
        _f(r["median_contrast"]), _f(r["median_edge_offset_px"], 2), _f(r["median_abs_edge_offset_px"], 2),
        _f(r["median_noise"], 4),
    )  # fmt: skip
    con.print(t)
    con.print(f"every image ({r['images']}) matches the SHA-256 frames.parquet records")
    _print_appearance(con, r["appearance"])
    if r["failures"]:
        con.print(
            f"[bold red]FAILED[/]: {len(r['failures'])} clear-air frame(s) do not show their horizon at the label"
            " (not seen, or the strongest step more than 1 px away); their scores would not mean what they say:"
        )
        for f in r["failures"][:10]:
            con.print(
                f"  frame {f['frame']} {f['camera']}: contrast {f['contrast']:.3f},"
                f" offset {f['edge_offset_px']:+.2f} px"
            )
    elif not r["clear_air"]:
        con.print(f"no clear-air frame to hold to its label ({r['measured']} measured; no haze model, or all hazy)")
    else:
        con.print(f"every clear-air frame ({r['clear_air']}) shows its horizon at the label")


def _print_appearance(con: Console, looks: dict | None) -> None:
    """One line: the issue #21 medians, each marked inside or outside real footage's range (never a failure)."""
    if not looks or not looks["medians"]:
        return
    parts = [
        f"{stat} {_f(looks['medians'][stat])} {'in' if ok else 'out' if ok is False else '-'} ({looks['band'][stat]})"
        for stat, ok in looks["in_band"].items()
    ]
    con.print(
        f"appearance, medians over {looks['frames']} frame(s) with a horizon against real footage's 10-90 % range"
        f" (horizon-bench appearance): {', '.join(parts)}",
        soft_wrap=True, markup=False, highlight=False,
    )  # fmt: skip
