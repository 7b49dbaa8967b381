"""Horizon lines in undistorted normalized coordinates: ``n . (x, y) = d`` with unit ``n``
pointing to the ground. Roll of a line is ``atan2(n_x, n_y)``, its pitch ``atan(d)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.scenes.camera import Camera


def wrap_deg(angle_deg):
    """Wrap degrees to (-180, 180]."""
    a = np.asarray(angle_deg, dtype=float)
    w = -((-a + 180.0) % 360.0) + 180.0
    return float(w) if w.ndim == 0 else w


def wrap_rad(angle_rad):
    """Wrap radians to (-pi, pi]."""
    a = np.asarray(angle_rad, dtype=float)
    w = -((-a + math.pi) % (2 * math.pi)) + math.pi
    return float(w) if w.ndim == 0 else w


@dataclass(frozen=True)
class HorizonLine:
    """``nx x + ny y = d`` in undistorted normalized coordinates; (nx, ny) a unit normal to the ground."""

    nx: float
    ny: float
    d: float

    @classmethod
    def from_homogeneous(cls, a: float, b: float, c: float) -> HorizonLine | None:
        """The line ``a x + b y + c = 0`` whose ground side is ``a x + b y + c > 0``; None if degenerate."""
        norm = math.hypot(a, b)
        if norm <= 1e-12 * max(1.0, abs(c)):
            return None
        return cls(a / norm, b / norm, -c / norm)

    @classmethod
    def from_roll_pitch(cls, roll_rad: float, pitch_rad: float) -> HorizonLine:
        """The line whose roll and pitch (as defined above) are the given angles."""
        return cls(math.sin(roll_rad), math.cos(roll_rad), math.tan(pitch_rad))

    @property
    def normal(self) -> np.ndarray:
        return np.array([self.nx, self.ny])

    @property
    def direction(self) -> np.ndarray:
        """Unit direction along the line, left to right when the line is level: ``(ny, -nx)``."""
        return np.array([self.ny, -self.nx])

    @property
    def foot(self) -> np.ndarray:
        """The point of the line closest to the principal point, ``d n``."""
        return self.d * self.normal

    @property
    def roll_rad(self) -> float:
        return math.atan2(self.nx, self.ny)

    @property
    def pitch_rad(self) -> float:
        return math.atan(self.d)

    @property
    def roll_deg(self) -> float:
        return math.degrees(self.roll_rad)

    @property
    def pitch_deg(self) -> float:
        return math.degrees(self.pitch_rad)

    def signed_distance(self, x, y) -> np.ndarray:
        """``n . (x, y) - d``: positive on the ground side (normalized units)."""
        return self.nx * np.asarray(x, float) + self.ny * np.asarray(y, float) - self.d


def fit_line_tls(points: np.ndarray, ground_point: np.ndarray) -> HorizonLine:
    """Total-least-squares line through points (N, 2); its normal is oriented towards ``ground_point``."""
    p = np.asarray(points, dtype=float)
    centroid = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - centroid, full_matrices=False)
    n = vt[-1]
    if n @ (np.asarray(ground_point, float) - centroid) < 0:
        n = -n
    return HorizonLine(float(n[0]), float(n[1]), float(n @ centroid))


def ideal_row(camera: Camera, nx, ny, d, u) -> np.ndarray:
    """Row (pixels of the ideal, undistorted image) where the line ``nx x + ny y = d`` crosses the
    column ``u`` (pixels); infinite or NaN where the line is vertical (``ny = 0``)."""
    x, _ = camera.pixel_to_normalized(u, camera.cy)
    with np.errstate(divide="ignore", invalid="ignore"):
        _, v = camera.normalized_to_pixel(x, (d - nx * x) / ny)
    return v
