"""Compile the project's numba kernels into their on-disk caches once, before the test workers
need them (``python -m tests.numba_warm``; started by ``tests/conftest.py`` when pytest-xdist runs).

Numba compiles a kernel on its first call and caches it beside its module. On a fresh clone the
three test workers would each compile the same kernels at the same time (about 20 s of CPU each
on the 2-core machine, 5 s of it robust's); one process doing it while the workers render saves
the other two. The work is the real path: detections of the float and fixed-point searches and
of robust on a small analytic sequence, and their scores, so the compiled signatures are those
the tests call.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from horizon_bench.benchmark.scoring import score_sequence
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.runner import run_on_sequence

from tests.conftest import write_analytic_sequence


def warm() -> None:
    """Detect and score a two-frame analytic sequence with every compiled detector."""
    with tempfile.TemporaryDirectory(prefix="hb-numba-warm-") as tmp:
        seq = write_analytic_sequence(Path(tmp) / "seq", frames=2, resolution=(160, 120))
        for name in ("gradient-sampling", "gradient-sampling-fxp", "robust"):
            run_on_sequence(seq, make_detector(name))
        score_sequence(seq)


if __name__ == "__main__":
    warm()
