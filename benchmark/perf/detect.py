"""``bench detect``: gradient sampling at the paper's parameters on a 1928x1208 frame, on one
core, with native distortion and without, beside the full-frame remap undistortion would need;
``robust`` at its defaults on the same frames, timed in the same run; and each datapath's
operations per frame (``detector.op_counts``). With a rendered sequence, both detectors again on
its images."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.perf.common import cycling, median_ms, paper_frames
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.images import read_image
from horizon_bench.detector.base import FrameInput, make_detector
from horizon_bench.detector.op_counts import compare_ops, gradient_sampling_ops, robust_ops
from horizon_bench.detector.undistort_search import undistort_image, undistort_maps
from horizon_bench.scenes.sequence import read_sequence

RENDERED_FRAMES = 8  # images of a rendered sequence cycled through (its first camera's first ones)


def detect_speed(repeats: int, rendered: Path | None = None) -> dict[str, Any]:
    """Median milliseconds per frame over ``repeats`` timed runs of each (the remap a tenth as
    many, at least 5), and their ratios: the quotients of the measured times. ``robust_ms`` is
    ``robust`` at its defaults on the same frames, ``ratio_robust`` its time over the paper's
    search (native distortion) measured in this run; ``ops`` the operations per frame of both
    datapaths and their ratios. ``rendered``: a sequence directory whose images are timed too
    (``rendered``: its frame size, both detectors' ms and their ratio)."""
    cv2.setNumThreads(1)  # one core, as the paper's embedded target
    cam, images, frames = paper_frames()
    native = make_detector("gradient-sampling", {"distortion": True})
    plain = make_detector("gradient-sampling", {"distortion": False})
    rob = make_detector("robust")
    undistort_maps(cam)  # built once (cached), not timed
    detect_ms = median_ms(cycling(native, images, frames), repeats)
    nodist_ms = median_ms(cycling(plain, images, frames), repeats)
    robust_ms = median_ms(cycling(rob, images, frames), repeats)
    remap_ms = median_ms(lambda: undistort_image(images[0], cam), max(5, repeats // 10))
    paper_ops, robust_count = gradient_sampling_ops(native.params, cam), robust_ops(rob.params, cam)
    out = {
        "machine": machine(),
        "frame": f"{cam.width}x{cam.height}",
        "params": native.params.model_dump(mode="json"),
        "detect_ms": detect_ms,
        "detect_nodist_ms": nodist_ms,
        "remap_ms": remap_ms,
        "ratio_distortion": detect_ms / nodist_ms,
        "ratio_remap": detect_ms / remap_ms,
        "robust_params": rob.params.model_dump(mode="json"),
        "robust_ms": robust_ms,
        "ratio_robust": robust_ms / detect_ms,
        "ops": {
            "gradient-sampling": paper_ops.to_dict(),
            "robust": robust_count.to_dict(),
            "ratio_robust": compare_ops(robust_count, paper_ops),
        },
    }
    if rendered is not None:
        out["rendered"] = rendered_speed(rendered, repeats)
    return out


def rendered_speed(root: Path, repeats: int) -> dict[str, Any]:
    """Both detectors at their defaults (the paper's search with native distortion) on up to
    :data:`RENDERED_FRAMES` rendered images of the sequence at ``root`` (its first camera), with
    their AHRS priors: median ms per frame each and ``ratio_robust``, robust's over the paper's."""
    seq = read_sequence(root)
    name = seq.camera_names[0]
    cal = seq.calibration(name)
    rows = seq.frames[(seq.frames.camera == name) & seq.frames.image.notna()].head(RENDERED_FRAMES)
    if rows.empty:
        raise HorizonBenchError(f"{root}: camera {name} has no rendered image (run  horizon-bench generate  first)")
    images = [read_image(root / r.image) for r in rows.itertuples(index=False)]
    frames = [FrameInput.from_row(cal, r) for r in rows.itertuples(index=False)]
    paper = make_detector("gradient-sampling", {"distortion": True})
    rob = make_detector("robust")
    for det in (paper, rob):
        det.prepare(cal)
    paper_ms = median_ms(cycling(paper, images, frames), repeats)
    robust_ms = median_ms(cycling(rob, images, frames), repeats)
    cam = cal.camera
    return {"sequence": str(root), "camera": name, "frame": f"{cam.width}x{cam.height}", "images": len(images),
            "detect_ms": paper_ms, "robust_ms": robust_ms, "ratio_robust": robust_ms / paper_ms}  # fmt: skip
