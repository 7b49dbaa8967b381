"""Lines that several commands print about a sequence (``generate`` and ``run``, after a render)."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console


def report_visibility(out: Path, con: Console) -> None:
    """The picture check after a render: one line, and a loud warning when clear-air frames fail."""
    from horizon_bench.render.visibility import summary
    from horizon_bench.scenes.sequence import read_sequence

    seq = read_sequence(out)
    r = summary(seq, seq.frames)
    con.print(
        f"{out}: horizon seen in {r['shown']}/{r['measured']} frame(s)"
        + (f" ({r['shown'] - r['seen']} at a ridge's skyline)" if r["shown"] > r["seen"] else "")
        + f"; median contrast {r['median_contrast']:.3f},"
        f" median edge offset {r['median_edge_offset_px']:+.2f} px (horizon-bench check {out})"
    )
    if r["failures"]:
        con.print(
            f"[bold red]WARNING[/]: {len(r['failures'])} clear-air frame(s) do not show their horizon at the label;"
            f" see  horizon-bench check {out}"
        )
