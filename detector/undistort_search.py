"""The alternative the paper argues against: undistort the whole frame, then search straight lines."""

from __future__ import annotations

import functools

import cv2
import numpy as np
from horizon_bench.detector.base import Detection, FrameInput
from horizon_bench.detector.gradient_sampling import GradientSampling, GradientSamplingParams
from horizon_bench.detector.prior import ahrs_prior
from horizon_bench.scenes.camera import Camera


@functools.lru_cache(maxsize=8)
def undistort_maps(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap`` maps from the ideal pinhole image (same camera matrix) to the distorted frame."""
    v, u = np.mgrid[0 : camera.height, 0 : camera.width].astype(np.float64)
    x, y = camera.pixel_to_normalized(u, v)  # ideal pixels: undistorted coordinates
    map_u, map_v = camera.undistorted_to_pixel(x, y)
    return cv2.convertMaps(map_u.astype(np.float32), map_v.astype(np.float32), cv2.CV_16SC2)


def undistort_image(image: np.ndarray, camera: Camera) -> np.ndarray:
    """The frame resampled to the ideal pinhole image, bilinear."""
    m1, m2 = undistort_maps(camera)
    return cv2.remap(image, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


class UndistortThenSearch(GradientSampling):
    """Full-image undistortion (``cv2.remap``), then the distortion-free gradient-sampling search."""

    name = "undistort-then-search"
    Params = GradientSamplingParams

    def prepare(self, calibration) -> None:
        undistort_maps(calibration.camera)

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        cal = frame.calibration
        prior = ahrs_prior(cal, frame.ahrs_yaw_deg, frame.ahrs_pitch_deg, frame.ahrs_roll_deg)
        if not prior.valid:
            return Detection(valid=False, extra={"reason": "prior off the image"})
        ideal = undistort_image(np.asarray(image), cal.camera) if cal.camera.has_distortion else image
        return self.search(ideal, cal.camera, prior, distort=False)
