"""``bench fxp``: the fixed-point detector's numba fast path at the paper's parameters on a
1928x1208 frame on one core, and how often a design picks the float detector's candidate."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from horizon_bench.benchmark.fxp_compare import compare_sequence
from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.perf.common import cycling, median_ms, paper_frames
from horizon_bench.detector.base import make_detector

AGREEMENT = ("pairs", "same", "neighbour", "other", "validity")  # the counts of fxp_compare, summed over sequences
SEQUENCES = Path("data/sequences")  # compared when none is named: every sequence there


def fxp_speed(formats: str, repeats: int, compare: list[Path], compare_formats: str) -> dict[str, Any]:
    """Milliseconds per frame (median of ``repeats``) and frames per minute of the ``formats``
    design, and the agreement of the ``compare_formats`` design with the float detector on each
    sequence of ``compare`` (``[]``: every ``data/sequences/*``; labels-only ones get analytic
    images): same candidate, a neighbouring one, or another; ``same_pct`` in percent."""
    cam, images, frames = paper_frames()
    fxp = make_detector("gradient-sampling-fxp", {"formats": formats})
    ms = median_ms(cycling(fxp, images, frames), repeats)
    roots = compare or sorted(p.parent for p in SEQUENCES.glob("*/frames.parquet"))
    agreement = {str(r): compare_sequence(r, compare_formats).to_dict() for r in roots}
    total = {k: sum(a[k] for a in agreement.values()) for k in AGREEMENT}
    return {"machine": machine(), "frame": f"{cam.width}x{cam.height}", "formats": formats,
            "params": fxp.params.model_dump(mode="json"), "fxp_ms": ms, "frames_per_minute": 60000.0 / ms,
            "compare_formats": compare_formats, "agreement": agreement, "agreement_total": total,
            "same_pct": 100.0 * total["same"] / total["pairs"] if total["pairs"] else None}  # fmt: skip
