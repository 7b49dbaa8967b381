"""The per-frame detection loop: the detector prepared once per camera before its first image, each
frame's prior from its row (named tuple or dict), a row without an image invalid without a call,
and the table's rows with their checksums."""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.detector.base import Detection, Detector, FrameInput
from horizon_bench.detector.frames import detect_frames, detection_row, detection_rows
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.lines import HorizonLine

CAMS = {name: Calibration(Camera.from_fov(64, 48, 60.0), name=name) for name in ("cam0", "cam1")}
Row = namedtuple("Row", "frame camera image ahrs_yaw_deg ahrs_pitch_deg ahrs_roll_deg")


class Recording(Detector):
    """Says what it was called with: the camera it was prepared for, and each frame's prior."""

    name = "recording"

    def __init__(self):
        super().__init__()
        self.calls: list[tuple] = []

    def prepare(self, calibration: Calibration) -> None:
        self.calls.append(("prepare", calibration.name))

    def detect(self, image, frame: FrameInput) -> Detection:
        self.calls.append(("detect", frame.calibration.name, frame.ahrs_pitch_deg, frame.ahrs_roll_deg))
        return Detection(valid=True, line=HorizonLine(0.0, 1.0, 0.01 * image.sum()), score=1.0)


def rows() -> list:
    return [Row(0, "cam0", "a", 0.0, 1.0, 2.0), Row(0, "cam1", None, 0.0, 3.0, 4.0),
            {"frame": 1, "camera": "cam0", "image": "b", "ahrs_yaw_deg": 0.0, "ahrs_pitch_deg": 5.0,
             "ahrs_roll_deg": 6.0}]  # fmt: skip


def image_of(row):
    name = row["image"] if isinstance(row, dict) else row.image
    return None if name is None else np.full((48, 64), 1 if name == "a" else 2, np.uint8)


def test_prepared_once_per_camera_and_a_row_without_an_image_is_invalid_uncalled():
    det = Recording()
    got = list(detect_frames(det, rows(), image_of, CAMS))
    assert [d.valid for _, d in got] == [True, False, True]
    assert det.calls == [("prepare", "cam0"), ("detect", "cam0", 1.0, 2.0), ("prepare", "cam1"),
                         ("detect", "cam0", 5.0, 6.0)]  # fmt: skip
    assert got[0][1].line.d == pytest.approx(0.01 * 48 * 64) and got[2][1].line.d == pytest.approx(0.02 * 48 * 64)
    assert all(math.isfinite(d.runtime_s) for _, d in (got[0], got[2]))  # Detector.run: timed


def test_rows_carry_their_checksums_and_a_bad_detection_is_refused():
    table = list(detection_rows(Recording(), rows(), image_of, CAMS, lambda r: f"sha-{image_of(r) is None}"))
    assert [(r["frame"], r["camera"], r["valid"], r["image_sha256"]) for r in table] == [
        (0, "cam0", True, "sha-False"), (0, "cam1", False, "sha-True"), (1, "cam0", True, "sha-False")]  # fmt: skip
    assert math.isnan(table[1]["roll_deg"]) and table[0]["roll_deg"] == pytest.approx(0.0)
    bad = Detection(valid=True, line=HorizonLine(0.0, 1.0, math.nan))
    with pytest.raises(HorizonBenchError, match="detector x: frame 0, camera cam0: returned valid=True with d = nan"):
        detection_row(rows()[0], bad, None, "x")


def test_errors_pass_through_and_what_came_before_is_kept():
    def failing(row):
        if isinstance(row, dict):
            raise HorizonBenchError("unreadable")
        return image_of(row)

    done = []
    with pytest.raises(HorizonBenchError, match="unreadable"):
        for pair in detect_frames(Recording(), rows(), failing, CAMS):
            done.append(pair)
    assert len(done) == 2
