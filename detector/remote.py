"""Detection as a Dask task on any machine: the client sends the images' bytes, the task sends rows.

A task gets the detector's name and parameters, the calibrations of the cameras it needs, the
frame rows (frame, camera, image path, AHRS prior) and each row's image file as bytes, and
returns the rows of the detection table (``detector.frames.detection_rows``). It reads nothing
from disk, so workers need no view of the sequence directory; the client (``detector.runner``)
checks each image's SHA-256 before it sends it and writes the table itself.
"""

from __future__ import annotations

from typing import Any

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.files import sha256_bytes
from horizon_bench.core.images import decode_image
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.frames import detection_rows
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
    # The rows carry their image's place in ``images``, so the image and checksum are looked up by it.
    indexed = [{**r, "_index": i} for i, r in enumerate(rows)]
    if len(indexed) != len(images):
        raise HorizonBenchError(f"{len(rows)} rows but {len(images)} images sent to the detection worker")

    def image(r: dict[str, Any]):
        digest, data = images[r["_index"]]
        if sha256_bytes(data) != digest:
            raise HorizonBenchError(f"{r['image']}: arrived damaged at the detection worker (SHA-256 differs)")
        cam = calibrations[r["camera"]].camera
        return decode_image(data, r["image"], (cam.width, cam.height))

    def recorded(r: dict[str, Any]) -> str:
        return images[r["_index"]][0]

    return list(detection_rows(make_detector(detector, params), indexed, image, calibrations, recorded))
