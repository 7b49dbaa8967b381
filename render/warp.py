"""From a pinhole render to the camera's k1/k2 image (renderer-independent).

Renderers draw an overscanned pinhole image (square pixels) that covers every ray the distorted
frame sees; the warp then samples it at the exact undistorted position of each output pixel
centre (Newton inverse from ``scenes``), computed once per camera. Radiance is interpolated
bilinearly, which cannot ring at the horizon's step; masks and depth take the nearest sample, so
no value is blended.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from horizon_bench.scenes.camera import Camera

MARGIN_PX = 2


@dataclass(frozen=True)
class Overscan:
    """The pinhole render for a camera: size, focal length and principal point (OpenCV pixels)."""

    camera: Camera
    width: int
    height: int
    f: float
    cx: float
    cy: float

    @property
    def pinhole(self) -> Camera:
        """The render's own camera: square pixels, no distortion."""
        return Camera(self.width, self.height, self.f, self.f, self.cx, self.cy)

    @property
    def is_identity(self) -> bool:
        """True when the render is already the camera's image (no distortion, same grid)."""
        c = self.camera
        return (
            not c.has_distortion
            and (self.width, self.height) == (c.width, c.height)
            and (self.f, self.cx, self.cy) == (c.fx, c.cx, c.cy)
            and c.fx == c.fy
        )


@functools.lru_cache(maxsize=16)
def overscan_for(camera: Camera, supersample: float = 1.0) -> Overscan:
    """The smallest pinhole render (plus a margin) that holds every ray of the camera's frame."""
    if not camera.has_distortion and camera.fx == camera.fy and supersample == 1.0:
        return Overscan(camera, camera.width, camera.height, camera.fx, camera.cx, camera.cy)
    ul, ur, vt, vb = camera.bounds
    s = np.linspace(0.0, 1.0, 513)
    u = np.concatenate([ul + s * (ur - ul), ul + s * (ur - ul), np.full_like(s, ul), np.full_like(s, ur)])
    v = np.concatenate([np.full_like(s, vt), np.full_like(s, vb), vt + s * (vb - vt), vt + s * (vb - vt)])
    x, y = camera.pixel_to_undistorted(u, v)
    f = max(camera.fx, camera.fy) * supersample
    x0, x1 = x.min() - MARGIN_PX / f, x.max() + MARGIN_PX / f
    y0, y1 = y.min() - MARGIN_PX / f, y.max() + MARGIN_PX / f
    width, height = math.ceil(f * (x1 - x0)), math.ceil(f * (y1 - y0))
    return Overscan(camera, width, height, f, -0.5 - f * x0, -0.5 - f * y0)


@functools.lru_cache(maxsize=16)
def warp_maps(over: Overscan) -> tuple[np.ndarray, np.ndarray]:
    """For every output pixel centre, where to sample the render (float32 maps for cv2.remap)."""
    cam = over.camera
    v, u = np.mgrid[0 : cam.height, 0 : cam.width].astype(float)
    x, y = cam.pixel_to_undistorted(u, v)
    map_u, map_v = (m.astype(np.float32) for m in over.pinhole.normalized_to_pixel(x, y))
    map_u.setflags(write=False)
    map_v.setflags(write=False)
    return map_u, map_v


def warp(render: np.ndarray, over: Overscan, nearest: bool = False) -> np.ndarray:
    """The camera's image from a pinhole render of size ``over``: bilinear, or nearest for labels."""
    if over.is_identity:
        return render
    if render.shape[:2] != (over.height, over.width):
        raise ValueError(f"render is {render.shape[:2]}, expected {(over.height, over.width)}")
    map_u, map_v = warp_maps(over)
    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    src = render.astype(np.float32) if render.dtype == np.float64 else render
    return cv2.remap(src, map_u, map_v, interp, borderMode=cv2.BORDER_REPLICATE)
