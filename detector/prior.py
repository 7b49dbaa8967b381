"""The AHRS prior (paper section 2.1): the horizon that the AHRS attitude predicts in an image.

The prior is the flat-earth horizon of the AHRS attitude seen through the calibrated mount. In
the image it is given, as in the paper, by a point P0 and a normal n; here in "ideal" pixels,
the pinhole image of the same camera matrix without distortion (``p = K (x, y, 1)``), where a
horizon is a straight line. A prior whose line does not cross the image is not valid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.detector.kernels import line_inside_limits
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line
from horizon_bench.scenes.horizon_curve import DistortedLine
from horizon_bench.scenes.lines import HorizonLine


@dataclass(frozen=True)
class PixelLine:
    """A line in ideal pixels: points ``p`` with ``n . (p - point) = 0``; unit ``n`` towards the ground."""

    point: np.ndarray
    normal: np.ndarray

    @property
    def direction(self) -> np.ndarray:
        return np.array([self.normal[1], -self.normal[0]])


def to_pixels(camera: Camera, line: HorizonLine) -> PixelLine:
    """A normalized-coordinate line as a point and unit normal in ideal pixels."""
    return PixelLine(camera.normalized_to_pixels(line.foot), camera.normal_to_pixels(line.normal))


def from_pixels(camera: Camera, line: PixelLine) -> HorizonLine:
    """An ideal-pixel line back to ``n . (x, y) = d`` in undistorted normalized coordinates."""
    n = camera.normal_to_normalized(line.normal)
    x0, y0 = camera.pixels_to_normalized(line.point)
    return HorizonLine(float(n[0]), float(n[1]), float(n[0] * x0 + n[1] * y0))


@dataclass(frozen=True)
class Prior:
    """The AHRS horizon in one image."""

    line: HorizonLine | None  # undistorted normalized coordinates
    pixel_line: PixelLine | None
    endpoints: np.ndarray | None  # (2, 2) ideal pixels: where the prior enters and leaves the image
    valid: bool

    @property
    def center(self) -> np.ndarray:
        return self.endpoints.mean(axis=0)


ENDPOINT_SAMPLES = 512


def visible_endpoints(camera: Camera, line: HorizonLine, exact: bool = False) -> np.ndarray | None:
    """First and last ideal-pixel points of the line's part inside the (distorted) image, or None.

    By default the line is sampled at ``ENDPOINT_SAMPLES`` points over the image's undistorted
    radius (a few pixels apart), as an onboard implementation would; ``exact`` takes the real
    roots of the border equations instead (slower).
    """
    if exact:
        limits = DistortedLine.from_line(camera, line).limits()
        if not limits:
            return None
        t = np.array([limits[0][0], limits[-1][1]])
    else:
        r = camera.undistorted_corner_radius()
        half = math.sqrt(max(r * r - line.d * line.d, 0.0))
        if half == 0.0:
            return None
        (x0, y0), (dx, dy) = line.foot, line.direction
        c = camera
        lo, hi = line_inside_limits(
            x0, y0, dx, dy, half, ENDPOINT_SAMPLES, c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.width, c.height
        )
        if not math.isfinite(lo):
            return None
        t = np.array([lo, hi])
    pts = line.foot[None, :] + t[:, None] * line.direction[None, :]
    return camera.normalized_to_pixels(pts)


def line_prior(camera: Camera, line: HorizonLine | None) -> Prior:
    """The prior for a given undistorted-normalized line (None: no line)."""
    if line is None:
        return Prior(None, None, None, False)
    ends = visible_endpoints(camera, line)
    return Prior(line, to_pixels(camera, line), ends, ends is not None)


def ahrs_prior(calibration: Calibration, yaw_deg: float, pitch_deg: float, roll_deg: float) -> Prior:
    """The AHRS prior for a calibrated camera and an AHRS attitude in degrees."""
    values = (yaw_deg, pitch_deg, roll_deg)
    if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
        return Prior(None, None, None, False)
    g = camera_down(Attitude(*values), calibration.mount)
    return line_prior(calibration.camera, flat_horizon_line(g))
