"""The AHRS prior itself, as a detector: what a system without vision would assume."""

from __future__ import annotations

import numpy as np
from horizon_bench.detector.base import Detection, Detector, FrameInput, Params
from horizon_bench.detector.prior import ahrs_prior


class AhrsOnly(Detector):
    name = "ahrs-only"
    Params = Params

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        prior = ahrs_prior(frame.calibration, frame.ahrs_yaw_deg, frame.ahrs_pitch_deg, frame.ahrs_roll_deg)
        if not prior.valid:
            return Detection(valid=False, extra={"reason": "prior off the image"})
        return Detection(
            valid=True, line=prior.line, point_px=prior.pixel_line.point, normal_px=prior.pixel_line.normal
        )
