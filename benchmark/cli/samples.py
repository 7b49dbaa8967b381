"""``--samples`` as the bench commands take it: the counts of ``bench quality`` and the count per
renderer of ``bench render``."""

from __future__ import annotations

from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.render.settings import MAX_SAMPLES


def samples_per_renderer(text: str, names: list[str]) -> dict[str, int]:
    """``bench render --samples``: one count for every renderer (``4``), or a count per renderer
    (``blender=4,mitsuba=2``, every renderer of ``names`` once), each from 1 to ``MAX_SAMPLES``."""
    allowed = f"a whole number from 1 to {MAX_SAMPLES}, or one per renderer like blender=4,mitsuba=2"
    if "=" not in text:
        counts = {r: text.strip() for r in names}
    else:
        pairs = [p.split("=", 1) for p in text.split(",")]
        counts = {p[0].strip(): p[-1].strip() for p in pairs}
        if any(len(p) != 2 for p in pairs) or len(counts) != len(pairs) or sorted(counts) != sorted(names):
            raise InvalidParameterError("--samples", text, f"{allowed} (one for each of {','.join(names)})")
    if not all(v.isascii() and v.isdigit() and 1 <= int(v) <= MAX_SAMPLES for v in counts.values()):
        raise InvalidParameterError("--samples", text, allowed)
    return {r: int(counts[r]) for r in names}


def sample_counts(text: str) -> list[int]:
    """``--samples``'s comma-separated counts: distinct whole numbers from 1 to ``MAX_SAMPLES``."""
    parts = [x.strip() for x in text.split(",")]
    counts = [int(x) for x in parts if x.isascii() and x.isdigit()]
    if len(counts) != len(parts) or len(set(counts)) != len(counts) or not all(1 <= n <= MAX_SAMPLES for n in counts):
        raise InvalidParameterError(
            "--samples", text, f"distinct comma-separated whole numbers from 1 to {MAX_SAMPLES}, like 1,4,16,64"
        )
    return counts
