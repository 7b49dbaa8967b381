"""An Ettinger-style vision-only detector: the line that best splits a downsampled image into two
low-variance classes (Ettinger et al. 2002), brighter class as sky. No AHRS prior.

On one channel the covariance criterion becomes ``J = 1 / (var_sky + var_ground)``. Each pixel
of the downsampled image carries its undistorted normalized coordinates, so candidate lines are
straight horizons in the real camera (distortion handled exactly). For every roll angle the
pixels are sorted by ``n . (x, y)``, and running sums give the two classes' variances for every
split at once.
"""

from __future__ import annotations

import functools
import math
from typing import Annotated

import cv2
import numpy as np
from horizon_bench.detector.base import Detection, Detector, FrameInput, Params, normalize_image, size_mismatch
from horizon_bench.detector.prior import to_pixels
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.lines import HorizonLine
from pydantic import Field, model_validator

# The most roll angles one frame may try (coarse and fine together).
MAX_ROLLS = 10_000


class EttingerParams(Params):
    width: Annotated[int, Field(ge=16, le=1024)] = 80
    roll_step_deg: Annotated[float, Field(gt=0.0, le=30.0)] = 3.0
    refine_step_deg: Annotated[float, Field(gt=0.0, le=5.0)] = 0.5
    min_fraction: Annotated[float, Field(gt=0.0, lt=0.5)] = 0.05
    min_contrast: Annotated[float, Field(ge=0.0, le=1.0)] = 0.01
    # Without colour, a monochrome split cannot tell an upright horizon from an inverted one
    # (a dark upper sky over a bright horizon band and ground): assume the aircraft is not
    # inverted, |roll of the line| <= max_roll_deg.
    max_roll_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 90.0

    @model_validator(mode="after")
    def _bounded_search(self) -> EttingerParams:
        # Tiny steps pass their own bounds yet ask for millions of split evaluations per frame.
        coarse = 2 * self.max_roll_deg / self.roll_step_deg + 1
        fine = 2 * self.roll_step_deg / self.refine_step_deg + 1
        if coarse + fine > MAX_ROLLS:
            raise ValueError(
                f"max_roll_deg {self.max_roll_deg:g}, roll_step_deg {self.roll_step_deg:g} and refine_step_deg"
                f" {self.refine_step_deg:g} give {coarse + fine:.3g} rolls"
                f" to try; at most {MAX_ROLLS} are allowed (raise roll_step_deg or refine_step_deg)"
            )
        return self


@functools.lru_cache(maxsize=16)
def _grid(camera: Camera, width: int) -> tuple[np.ndarray, int, int]:
    """Undistorted normalized coordinates (h*w, 2) of the downsampled pixel centres."""
    w = min(width, camera.width)
    h = max(2, round(camera.height * w / camera.width))
    sx, sy = camera.width / w, camera.height / h
    v, u = np.mgrid[0:h, 0:w].astype(float)
    x, y = camera.pixel_to_undistorted((u + 0.5) * sx - 0.5, (v + 0.5) * sy - 0.5)
    return np.stack([x.ravel(), y.ravel()], -1), w, h


def _best_split(proj: np.ndarray, vals: np.ndarray, min_n: int):
    """Best (J, d, contrast) over splits of pixels sorted by ``proj``; ground is ``proj > d``."""
    order = np.argsort(proj, kind="stable")
    s, iv = proj[order], vals[order]
    n = len(s)
    c1 = np.cumsum(iv)
    c2 = np.cumsum(iv * iv)
    k = np.arange(min_n, n - min_n)  # the first k pixels are sky
    sky_mean = c1[k - 1] / k
    sky_var = c2[k - 1] / k - sky_mean**2
    g_n = n - k
    g_mean = (c1[-1] - c1[k - 1]) / g_n
    g_var = (c2[-1] - c2[k - 1]) / g_n - g_mean**2
    j = 1.0 / (np.maximum(sky_var, 0) + np.maximum(g_var, 0) + 1e-9)
    j = np.where(sky_mean > g_mean, j, -np.inf)
    if not np.isfinite(j).any():
        return -np.inf, math.nan, 0.0
    i = int(np.argmax(j))
    kk = k[i]
    return float(j[i]), 0.5 * (s[kk - 1] + s[kk]), float(sky_mean[i] - g_mean[i])


class Ettinger(Detector):
    name = "ettinger"
    Params = EttingerParams
    uses_prior = False

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        p = self.params
        cam = frame.calibration.camera
        img = normalize_image(image)
        if (mismatch := size_mismatch(img, cam)) is not None:
            return mismatch
        xy, w, h = _grid(cam, p.width)
        vals = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA).ravel().astype(np.float64)
        min_n = max(1, int(p.min_fraction * len(vals)))

        def score(roll: float):
            n = np.array([math.sin(roll), math.cos(roll)])
            return (*_best_split(xy @ n, vals, min_n), roll)

        limit = math.radians(p.max_roll_deg)
        coarse = [score(r) for r in np.radians(np.arange(-p.max_roll_deg, p.max_roll_deg + 1e-9, p.roll_step_deg))]
        best = max(coarse, key=lambda c: c[0])
        fine = np.radians(np.arange(-p.roll_step_deg, p.roll_step_deg + 1e-9, p.refine_step_deg))
        best = max((score(np.clip(best[3] + dr, -limit, limit)) for dr in fine), key=lambda c: c[0])
        j, d, contrast, roll = best
        if not np.isfinite(j) or contrast < p.min_contrast:
            return Detection(valid=False, extra={"reason": "no contrast"})
        line = HorizonLine(math.sin(roll), math.cos(roll), float(d))
        px = to_pixels(cam, line)
        return Detection(valid=True, line=line, point_px=px.point, normal_px=px.normal, score=contrast)
