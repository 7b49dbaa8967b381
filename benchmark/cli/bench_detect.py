"""The tables ``horizon-bench bench detect`` prints (the benchmark is ``benchmark.perf.detect``)."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table


def print_detect_speed(result: dict) -> None:
    """Milliseconds per frame of each measurement, the ratios, and both datapaths' operations per frame."""
    console = Console()
    t = Table(title=f"detect on {result['machine']['cpu']} ({result['machine']['host']}), one core")
    t.add_column("measurement")
    t.add_column("median ms", justify="right")
    t.add_row("gradient sampling, native distortion", f"{result['detect_ms']:.3f}")
    t.add_row("gradient sampling, distortion-free", f"{result['detect_nodist_ms']:.3f}")
    t.add_row(f"cv2.remap of the full {result['frame']} frame", f"{result['remap_ms']:.3f}")
    t.add_row("robust, defaults", f"{result['robust_ms']:.3f}")
    rendered = result.get("rendered")
    if rendered:
        where = f"{rendered['frame']} rendered ({rendered['images']} images of {rendered['sequence']})"
        t.add_row(f"gradient sampling, {where}", f"{rendered['detect_ms']:.3f}")
        t.add_row(f"robust, {where}", f"{rendered['robust_ms']:.3f}")
    console.print(t)
    console.print(
        f"distortion costs x{result['ratio_distortion']:.2f} of the distortion-free search;"
        f" the whole detector takes {result['ratio_remap']:.3f} of one full-frame remap;"
        f" robust takes x{result['ratio_robust']:.2f} of the paper's search"
        + (f" (x{rendered['ratio_robust']:.2f} on the rendered frames)" if rendered else "")
    )
    ops = result["ops"]
    o = Table(title=f"datapath operations per {result['frame']} frame (fixed schedule: every loop at its full trips)")
    o.add_column("operation")
    o.add_column("paper's search", justify="right")
    o.add_column("robust", justify="right")
    o.add_column("robust / paper", justify="right")
    for k in ops["gradient-sampling"]["total"]:  # the categories of detector.op_counts, in its order
        ratio = ops["ratio_robust"][k]
        o.add_row(k, f"{ops['gradient-sampling']['total'][k]:,}", f"{ops['robust']['total'][k]:,}",
                  "-" if ratio != ratio else f"{ratio:.2f}")  # fmt: skip
    console.print(o)
