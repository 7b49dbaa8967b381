"""What the benchmarks share: the median timer, the paper's analytic frames, a spec cut to its
first camera, and Mitsuba's sky bake timed apart from the renders."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from horizon_bench.detector.base import Detector, FrameInput
from horizon_bench.scenes.attitude import Attitude
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SequenceSpec
from horizon_bench.scenes.synthetic import horizon_image


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    """The median wall time of ``repeats`` calls of ``fn``, in milliseconds, after one untimed
    warm-up call (compilation, caches)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def paper_frames() -> tuple[Camera, list[np.ndarray], list[FrameInput]]:
    """(camera, images, frames): eight analytic frames of the paper's FPGA camera (AR0231, 1928x1208,
    behind a 60 deg lens with mild barrel distortion), each with an AHRS prior 4 deg off in pitch and roll."""
    # The RTL package imports amaranth at import time: only the benchmarks that need its camera load it.
    from horizon_bench.detector.fpga.rtl.table1 import PAPER_CAMERA

    cal = Calibration(PAPER_CAMERA)
    attitudes = [(0.0, 2.0 + 0.5 * i, -10.0 + 2.5 * i) for i in range(8)]
    images = [horizon_image(PAPER_CAMERA, Attitude(*a), seed=i) for i, a in enumerate(attitudes)]
    frames = [FrameInput(cal, y, p + 4.0, r - 4.0) for y, p, r in attitudes]
    return PAPER_CAMERA, images, frames


def cycling(detector: Detector, images: list[np.ndarray], frames: list[FrameInput]) -> Callable[[], None]:
    """A call that detects on the next of ``images`` each time (round the list), so that no
    timing sees one frame's caches alone."""
    state = {"i": 0}

    def call() -> None:
        i = state["i"] = (state["i"] + 1) % len(images)
        detector.detect(images[i], frames[i])

    return call


def timed_sky_bake(root: Path, spec: SequenceSpec) -> float:
    """Bake Mitsuba's sky of ``spec`` into the sequence at ``root``; seconds taken (once per
    sequence, so benchmarks report it apart from the renders)."""
    from horizon_bench.render.mitsuba.sky import load_sky  # mitsuba: loaded only when it is timed

    t = time.perf_counter()
    load_sky(root, spec)
    return time.perf_counter() - t
