"""What ``horizon-bench bench render`` and ``bench quality`` print (the benchmarks are
``benchmark.perf.render`` and ``benchmark.perf.quality``)."""

from __future__ import annotations

import statistics

from rich.console import Console
from rich.table import Table


def _title(result: dict, label: str) -> str:
    spp = ", ".join(f"{r} {n} spp" for r, n in result["samples"].items())
    workers = result.get("workers", 1)
    on = f"{workers} worker processes" if workers > 1 else "one process"
    return f"render {result['resolution']}, {spp}, {on}, {label} on {result['machine']['cpu']}"


def print_render_speed(result: dict, names: list[str], looks: list[str]) -> None:
    """Seconds per frame per preset and renderer; with ``looks``, per look and its ratio to the first."""
    if looks:
        _print_looks(result, names, looks)
        return
    rows = {r: result["renderers"][r]["presets"] for r in names}
    t = Table(title=_title(result, ", ".join(" ".join(result["renderers"][r]["renderer"].values()) for r in names)))
    t.add_column("preset")
    for r in names:
        t.add_column(f"{r} first frame s", justify="right")
        t.add_column(f"{r} s per frame", justify="right")
    for name in rows[names[0]]:
        t.add_row(name, *(f"{rows[r][name][k]:{f}}" for r in names for k, f in (("first_s", ".1f"),
                                                                                 ("s_per_frame", ".2f"))))  # fmt: skip
    Console().print(t)
    if "mitsuba" in names:
        bakes = [v["sky_bake_s"] for v in rows["mitsuba"].values()]
        Console().print(f"mitsuba's sky bake (once per sequence, cached): {statistics.median(bakes):.1f} s median")


def _print_looks(result: dict, names: list[str], looks: list[str]) -> None:
    for r in names:
        rows = result["renderers"][r]["looks"]
        t = Table(title=_title(result, " ".join(result["renderers"][r]["renderer"].values())))
        t.add_column("preset")
        for look in looks:
            t.add_column(f"{look} s per frame", justify="right")
        for look in looks[1:]:
            t.add_column(f"{look} / {looks[0]}", justify="right")
        for name in rows[looks[0]]:
            per = [rows[look][name]["s_per_frame"] for look in looks]
            t.add_row(name, *(f"{v:.2f}" for v in per), *(f"x{v / per[0]:.2f}" for v in per[1:]))
        Console().print(t)


def print_render_quality(result: dict, counts: list[int], out: str) -> None:
    """Seconds and noise per sample count and renderer, and where the figure went."""
    for r, f in result["renderers"].items():
        for n, s, e, g in zip(counts, f["seconds"], f["rms_vs_reference"], f["ground_rms_vs_reference"], strict=True):
            Console().print(f"{r:8s} {n:>4} spp {s:6.1f} s (with start-up)  rms {e:.4f}, ground {g:.4f}")
        if "sky_bake_s" in f:
            Console().print(f"{r:8s} sky bake (once per sequence, not in the times above) {f['sky_bake_s']:.1f} s")
    Console().print(f"figure written to {out}")
