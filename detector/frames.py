"""The per-frame detection loop: one detector over frame-table rows, and the detection table's row.

Every caller that runs a detector over frames goes through :func:`detect_frames` (or
:func:`detection_rows`, its rows): the runner (``detector.runner.run_on_sequence``), the Dask
detection task (``detector.remote``), the sweeps (``benchmark.sweeps``), the figures and the
float / fixed-point comparison. It prepares the detector once per camera, builds each frame's
:class:`~horizon_bench.detector.base.FrameInput` from its row (``FrameInput.from_row``) and
reports a row without an image as an invalid detection, so those rules are written once.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any

import numpy as np
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.core.tables import DETECTIONS
from horizon_bench.detector.base import Detection, Detector, FrameInput
from horizon_bench.scenes.calibration import Calibration

# A frame-table row: a named tuple (``DataFrame.itertuples``), a pandas row or a dict, with at
# least ``frame`` and ``camera`` and, where the detector uses the prior, ``ahrs_*_deg``.
Row = Any
ImageOf = Callable[[Row], "np.ndarray | None"]

LINE_COLUMNS = DETECTIONS.finite_when[1]  # nx, ny, d, roll_deg, pitch_deg: finite on a valid row


def row_field(row: Row, name: str) -> Any:
    """Column ``name`` of a frame-table row of any of the three kinds :data:`Row` names."""
    return row[name] if isinstance(row, Mapping) else getattr(row, name)


def detect_frames(
    detector: Detector,
    frames: Iterable[Row],
    image: ImageOf,
    calibrations: Mapping[str, Calibration],
) -> Iterator[tuple[Row, Detection]]:
    """Run ``detector`` on each row of ``frames`` in order; yields ``(row, detection)`` pairs.

    ``image(row)`` gives the row's image as stored (8- or 16-bit, or float; what
    ``Detector.run`` takes) or None where the row has none yet: that row is ``Detection(valid=False)``
    and the detector is not called. (A detector that reads no pixels, such as ``ahrs-only``, still
    needs an array here: pass an empty one.) ``calibrations`` maps each camera named by a row to
    its calibration; the detector is prepared for a camera before that camera's first image.

    Lazy: a caller that keeps what is done when a later row fails (the runner's partial table)
    consumes the pairs one by one; errors from ``image`` or the detector pass through unchanged.
    A caller that wants the detection table's rows uses :func:`detection_rows`.
    """
    prepared: set[str] = set()
    for row in frames:
        camera = str(row_field(row, "camera"))
        cal = calibrations[camera]
        if camera not in prepared:
            detector.prepare(cal)
            prepared.add(camera)
        img = image(row)
        yield row, Detection(valid=False) if img is None else detector.run(img, FrameInput.from_row(cal, row))


def detection_rows(
    detector: Detector,
    frames: Iterable[Row],
    image: ImageOf,
    calibrations: Mapping[str, Calibration],
    image_sha256: Callable[[Row], str | None] | None = None,
) -> Iterator[dict[str, Any]]:
    """:func:`detect_frames` as the detection table's rows (:func:`detection_row`), in order;
    ``image_sha256(row)``: the checksum each row records (None without it)."""
    for row, det in detect_frames(detector, frames, image, calibrations):
        sha = image_sha256(row) if image_sha256 is not None else None
        yield detection_row(row, det, sha, detector.name)


def detection_row(row: Row, det: Detection, image_sha256: str | None = None, detector: str = "the detector") -> dict:
    """The detection table's row of ``det`` on frame row ``row``. A valid detection without a
    finite line is a bug of ``detector`` (it must say valid=False): refused in one line."""
    line = det.line if det.valid else None
    frame, camera = int(row_field(row, "frame")), str(row_field(row, "camera"))
    if det.valid:
        values = (
            dict(zip(LINE_COLUMNS, (line.nx, line.ny, line.d, det.roll_deg, det.pitch_deg), strict=True))
            if line
            else {}
        )
        bad = next((c for c in LINE_COLUMNS if not np.isfinite(values.get(c, np.nan))), None)
        if bad is not None:
            raise HorizonBenchError(
                f"detector {detector}: frame {frame}, camera {camera}: returned valid=True with"
                f" {bad} = {values.get(bad, 'no line')}; a detection without a finite line must be valid=False"
                " (a bug in the detector)"
            )
    return {
        "frame": frame,
        "camera": camera,
        "valid": bool(det.valid),
        "nx": line.nx if line else np.nan,
        "ny": line.ny if line else np.nan,
        "d": line.d if line else np.nan,
        "roll_deg": det.roll_deg,
        "pitch_deg": det.pitch_deg,
        "score": float(det.score),
        "runtime_s": float(det.runtime_s),
        "polyline_px": json.dumps([np.round(p, 2).tolist() for p in det.polyline_px]),
        "image_sha256": image_sha256,
        # A detector's own per-frame columns (the fixed-point detector's overflow counts).
        **det.extra.get("columns", {}),
    }
