"""Images made from the analytic truth, without a renderer: a sky brighter than a textured ground,
meeting at the exact (anti-aliased) horizon. For detector tests and for timing detectors, where
what matters is that the horizon is where the labels say."""

from __future__ import annotations

import cv2
import numpy as np

from scenes.attitude import Attitude, Mount, camera_down
from scenes.camera import Camera
from scenes.seeding import rng


def horizon_image(
    camera: Camera,
    attitude: Attitude,
    mount: Mount | None = None,
    dip_rad: float = 0.0,
    seed: int = 0,
    contrast: float = 0.35,
    noise: float = 0.01,
) -> np.ndarray:
    """A 16-bit monochrome image: sky brighter than ground, the edge where the true horizon is."""
    gen = rng(seed, "synthetic-image")
    g = camera_down(attitude, mount or Mount())
    rays = camera.pixel_rays()
    # Angle below the horizon's cone, in radians, per pixel (positive on the ground).
    below = np.arcsin(np.clip(rays @ g, -1.0, 1.0)) - dip_rad
    px = below * camera.fy  # about pixels near the centre
    ground_w = np.clip(0.5 + px, 0.0, 1.0)
    sky = 0.78 - 0.25 * np.clip(-below, 0, None)
    texture = cv2.GaussianBlur(gen.standard_normal(rays.shape[:2]).astype(np.float32), (0, 0), 6.0)
    texture /= max(float(texture.std()), 1e-6)
    ground = 0.78 - contrast + 0.04 * texture - 0.2 * np.clip(below, 0, None)
    img = (1 - ground_w) * sky + ground_w * ground + noise * gen.standard_normal(rays.shape[:2])
    return (np.clip(img, 0, 1) * 65535).astype(np.uint16)
