"""``bench detect``: gradient sampling at the paper's parameters on a 1928x1208 frame, on one
core, with native distortion and without, beside the full-frame remap undistortion would need."""

from __future__ import annotations

from typing import Any

import cv2
from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.perf.common import cycling, median_ms, paper_frames
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.undistort_search import undistort_image, undistort_maps


def detect_speed(repeats: int) -> dict[str, Any]:
    """Median milliseconds per frame over ``repeats`` timed runs of each (the remap a tenth as
    many, at least 5), and their ratios: the quotients of the measured times."""
    cv2.setNumThreads(1)  # one core, as the paper's embedded target
    cam, images, frames = paper_frames()
    native = make_detector("gradient-sampling", {"distortion": True})
    plain = make_detector("gradient-sampling", {"distortion": False})
    undistort_maps(cam)  # built once (cached), not timed
    detect_ms = median_ms(cycling(native, images, frames), repeats)
    nodist_ms = median_ms(cycling(plain, images, frames), repeats)
    remap_ms = median_ms(lambda: undistort_image(images[0], cam), max(5, repeats // 10))
    return {
        "machine": machine(),
        "frame": f"{cam.width}x{cam.height}",
        "params": native.params.model_dump(mode="json"),
        "detect_ms": detect_ms,
        "detect_nodist_ms": nodist_ms,
        "remap_ms": remap_ms,
        "ratio_distortion": detect_ms / nodist_ms,
        "ratio_remap": detect_ms / remap_ms,
    }
