"""Detection as a Dask task on any machine: the client sends the images' bytes, the task sends rows.

A task gets the detector's name and parameters, the calibrations of the cameras it needs, the
frame rows (frame, camera, image path, AHRS prior) and each row's image file as bytes, and
returns the rows of the detection table (``detector.runner.detection_row``). It reads nothing
from disk, so workers need no view of the sequence directory; the client (``detector.runner``)
checks each image's SHA-256 before it sends it and writes the table itself.
"""

from __future__ import annotations

import hashlib
from types import SimpleNamespace
from typing import Any

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.images import decode_image
from horizon_bench.detector.base import FrameInput, make_detector
from horizon_bench.scenes.calibration import Calibration

# Frame columns a task needs: the row's identity, its image and the prior.
ROW_COLUMNS = ("frame", "camera", "image", "ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg")


def detect_chunk_task(
    detector: str,
    params: dict[str, Any],
    calibrations: dict[str, Calibration],
    rows: list[dict[str, Any]],
    images: list[tuple[str, bytes]],
) -> list[dict[str, Any]]:
    """Detection rows for ``rows``, whose images come as ``(sha256, bytes)`` in the same order."""
    from horizon_bench.detector.runner import detection_row

    det = make_detector(detector, params)
    prepared: set[str] = set()
    out = []
    for r, (digest, data) in zip(rows, images, strict=True):
        if hashlib.sha256(data).hexdigest() != digest:
            raise HorizonBenchError(f"{r['image']}: arrived damaged at the detection worker (SHA-256 differs)")
        cal = calibrations[r["camera"]]
        if r["camera"] not in prepared:
            det.prepare(cal)
            prepared.add(r["camera"])
        image = decode_image(data, r["image"], (cal.camera.width, cal.camera.height))
        frame = FrameInput(cal, r["ahrs_yaw_deg"], r["ahrs_pitch_deg"], r["ahrs_roll_deg"])
        out.append(detection_row(SimpleNamespace(**r), det.run(image, frame), digest, detector))
    return out
