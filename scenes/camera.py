"""The camera model: pinhole intrinsics plus k1/k2 radial distortion, OpenCV pixel convention.

Pixels: the centre of the top-left pixel is (0, 0), u to the right, v down, so the image covers
``[-0.5, width - 0.5] x [-0.5, height - 0.5]``. Normalized coordinates:
``x = (u - cx) / fx``, ``y = (v - cy) / fy`` (distorted, as seen in the image); the undistorted
ones are the pinhole projection ``(X / Z, Y / Z)`` of a camera-frame point. "Ideal" pixels are
undistorted normalized coordinates taken through the same camera matrix, ``K (x, y, 1)``: the
pinhole image, where a horizon is a straight line. The map between pixels and normalized
coordinates is written once, in :meth:`Camera.pixel_to_normalized` and
:meth:`Camera.normalized_to_pixel`; the array and line-normal forms build on them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from horizon_bench.core.errors import (
    InvalidParameterError,
    require_finite,
    require_positive,
    require_positive_int,
)
from horizon_bench.scenes import distortion


@dataclass(frozen=True)
class Camera:
    """Intrinsics (pixels) and radial distortion of one camera; validated on construction."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0

    def __post_init__(self) -> None:
        set_ = functools.partial(object.__setattr__, self)
        set_("width", require_positive_int("camera.width", self.width))
        set_("height", require_positive_int("camera.height", self.height))
        set_("fx", require_positive("camera.fx", self.fx))
        set_("fy", require_positive("camera.fy", self.fy))
        set_("k1", require_finite("camera.k1", self.k1))
        set_("k2", require_finite("camera.k2", self.k2))
        for name, size in (("cx", self.width), ("cy", self.height)):
            value = require_finite(f"camera.{name}", getattr(self, name))
            if not -0.5 <= value <= size - 0.5:
                raise InvalidParameterError(
                    f"camera.{name}",
                    value,
                    f"the principal point must lie inside the image, in [-0.5, {size - 0.5:g}] px",
                )
            set_(name, value)
        distortion.check_invertible(self.k1, self.k2, self.corner_radius())

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, k1: float = 0.0, k2: float = 0.0) -> Camera:
        """Square pixels, centred principal point, ``hfov_deg`` the pinhole horizontal field of view."""
        hfov = require_finite("camera.hfov_deg", hfov_deg)
        if not 0.0 < hfov < 179.0:
            raise InvalidParameterError("camera.hfov_deg", hfov_deg, "must lie in (0, 179) deg")
        w = require_positive_int("camera.width", width)
        h = require_positive_int("camera.height", height)
        f = (w / 2.0) / math.tan(math.radians(hfov) / 2.0)
        return cls(w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, k1, k2)

    # -- conversions ------------------------------------------------------------------------
    @property
    def has_distortion(self) -> bool:
        return self.k1 != 0.0 or self.k2 != 0.0

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def pixel_to_normalized(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Pixels to distorted normalized coordinates."""
        return (np.asarray(u, float) - self.cx) / self.fx, (np.asarray(v, float) - self.cy) / self.fy

    def normalized_to_pixel(self, x_d, y_d) -> tuple[np.ndarray, np.ndarray]:
        """Distorted normalized coordinates to pixels."""
        return np.asarray(x_d, float) * self.fx + self.cx, np.asarray(y_d, float) * self.fy + self.cy

    def pixels_to_normalized(self, uv) -> np.ndarray:
        """Points (..., 2) in pixels to normalized coordinates (..., 2); ideal pixels give undistorted ones."""
        p = np.asarray(uv, float)
        return np.stack(self.pixel_to_normalized(p[..., 0], p[..., 1]), axis=-1)

    def normalized_to_pixels(self, xy) -> np.ndarray:
        """Points (..., 2) in normalized coordinates to pixels (..., 2); undistorted ones give ideal pixels."""
        p = np.asarray(xy, float)
        return np.stack(self.normalized_to_pixel(p[..., 0], p[..., 1]), axis=-1)

    def normal_to_pixels(self, n) -> np.ndarray:
        """A line's normal (..., 2) in normalized coordinates to its unit normal in pixels (..., 2).

        Points map by ``diag(fx, fy)``, so a normal maps by its inverse transpose, ``diag(1/fx, 1/fy)``.
        """
        m = np.asarray(n, float) / np.array([self.fx, self.fy])
        with np.errstate(invalid="ignore", divide="ignore"):  # a zero (invalid) normal gives NaN
            return m / np.linalg.norm(m, axis=-1, keepdims=True)

    def normal_to_normalized(self, m) -> np.ndarray:
        """A line's normal (..., 2) in pixels to its unit normal in normalized coordinates (..., 2)."""
        n = np.asarray(m, float) * np.array([self.fx, self.fy])
        with np.errstate(invalid="ignore", divide="ignore"):
            return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def distort(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Undistorted to distorted normalized coordinates."""
        return distortion.distort(x, y, self.k1, self.k2)

    def undistort(self, x_d, y_d) -> tuple[np.ndarray, np.ndarray]:
        """Distorted to undistorted normalized coordinates (exact Newton inverse)."""
        return distortion.undistort(x_d, y_d, self.k1, self.k2)

    def undistorted_to_pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Undistorted normalized coordinates to pixels (distortion applied)."""
        return self.normalized_to_pixel(*self.distort(x, y))

    def pixel_to_undistorted(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Pixels to undistorted normalized coordinates."""
        return self.undistort(*self.pixel_to_normalized(u, v))

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera-frame points (..., 3) to pixels; points at or behind the camera give NaN."""
        p = np.asarray(points_cam, dtype=float)
        z = p[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(z > 0, p[..., 0] / z, np.nan)
            y = np.where(z > 0, p[..., 1] / z, np.nan)
        return self.undistorted_to_pixel(x, y)

    def unproject(self, u, v) -> np.ndarray:
        """Pixels to unit rays in the camera frame, shape (..., 3)."""
        x, y = self.pixel_to_undistorted(u, v)
        rays = np.stack([x, y, np.ones_like(x)], axis=-1)
        return rays / np.linalg.norm(rays, axis=-1, keepdims=True)

    def pixel_rays(self) -> np.ndarray:
        """Unit rays through every pixel centre, (height, width, 3), cached per camera."""
        return _pixel_rays(self)

    # -- the image's extent -----------------------------------------------------------------
    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(u_left, u_right, v_top, v_bottom): the image's outer edges in pixels."""
        return -0.5, self.width - 0.5, -0.5, self.height - 0.5

    def contains(self, u, v, tol: float = 0.0) -> np.ndarray:
        """True where (u, v) lies inside the image (edges included, widened by ``tol`` px)."""
        ul, ur, vt, vb = self.bounds
        u = np.asarray(u, float)
        v = np.asarray(v, float)
        return (u >= ul - tol) & (u <= ur + tol) & (v >= vt - tol) & (v <= vb + tol)

    def corner_radius(self) -> float:
        """Largest distorted normalized radius in the image (at its farthest corner)."""
        ul, ur, vt, vb = self.bounds
        xs, ys = self.pixel_to_normalized(np.array([ul, ur]), np.array([vt, vb]))
        return float(np.sqrt(np.max(xs**2) + np.max(ys**2)))

    def undistorted_corner_radius(self) -> float:
        """Undistorted radius of the farthest corner: no image point lies farther out."""
        return _undistorted_corner_radius(self)

    def fov_deg(self) -> tuple[float, float, float]:
        """Horizontal, vertical and diagonal field of view in degrees (edges through the principal point)."""
        ul, ur, vt, vb = self.bounds

        def span(u0, v0, u1, v1) -> float:
            r = self.unproject(np.array([u0, u1]), np.array([v0, v1]))
            return math.degrees(math.acos(float(np.clip(r[0] @ r[1], -1.0, 1.0))))

        return (
            span(ul, self.cy, ur, self.cy),
            span(self.cx, vt, self.cx, vb),
            span(ul, vt, ur, vb),
        )

    def scaled(self, width: int, height: int) -> Camera:
        """The same lens on a sensor resampled to ``width`` x ``height`` pixels."""
        sx = require_positive_int("resolution.width", width) / self.width
        sy = require_positive_int("resolution.height", height) / self.height
        return replace(
            self,
            width=width,
            height=height,
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
        )

    def to_dict(self) -> dict[str, Any]:
        """The camera form of sequence.json (without the mount)."""
        return {
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "k1": self.k1,
            "k2": self.k2,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "camera") -> Camera:
        """Build from the camera form; missing fields raise naming ``where``."""
        missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy") if k not in data]
        if missing:
            raise InvalidParameterError(f"{where}.{missing[0]}", None, "is required")
        return cls(
            data["width"],
            data["height"],
            data["fx"],
            data["fy"],
            data["cx"],
            data["cy"],
            data.get("k1", 0.0),
            data.get("k2", 0.0),
        )


@functools.lru_cache(maxsize=64)
def _undistorted_corner_radius(camera: Camera) -> float:
    return float(distortion.undistort_radius(camera.corner_radius(), camera.k1, camera.k2))


@functools.lru_cache(maxsize=4)
def _pixel_rays(camera: Camera) -> np.ndarray:
    v, u = np.mgrid[0 : camera.height, 0 : camera.width].astype(float)
    rays = camera.unproject(u, v)
    rays.setflags(write=False)
    return rays
