"""Images made from the analytic truth, without a renderer: a sky brighter than a softly textured
ground, meeting at the exact (anti-aliased) horizon, drawn straight in the camera's own geometry
(distortion included: every pixel centre's ray from ``scenes.camera``). For detector tests and for
timing detectors, where what matters is that the horizon is where the labels say. The analytic
renderer of sequences (``generate --renderer analytic``, ``render.analytic``) draws the same levels.
"""

from __future__ import annotations

import cv2
import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import below_horizon

# Full-scale levels: the sky at the horizon, the step down to the ground, the ground texture's
# standard deviation and its correlation length (pixels).
SKY_LEVEL, CONTRAST, TEXTURE, TEXTURE_SIGMA_PX = 0.78, 0.35, 0.04, 6.0


def ground_weight(below: np.ndarray, camera: Camera) -> np.ndarray:
    """The ground's share of each pixel (0 to 1) from ``below`` (rad, :func:`scenes.horizon.below_horizon`):
    a one-pixel ramp centred on the exact horizon."""
    return np.clip(0.5 + below * camera.fy, 0.0, 1.0)


def levels(camera: Camera, below: np.ndarray, gen: np.random.Generator, contrast: float = CONTRAST) -> np.ndarray:
    """Full-scale levels in [0, 1] per pixel, from each pixel's angle ``below`` the horizon (rad):
    the sky darkening upwards, the ground textured (from ``gen``) and darkening downwards, mixed at
    the horizon."""
    w = ground_weight(below, camera)
    sky = SKY_LEVEL - 0.25 * np.clip(-below, 0, None)
    texture = cv2.GaussianBlur(gen.standard_normal(below.shape).astype(np.float32), (0, 0), TEXTURE_SIGMA_PX)
    texture /= max(float(texture.std()), 1e-6)
    ground = SKY_LEVEL - contrast + TEXTURE * texture - 0.2 * np.clip(below, 0, None)
    return (1 - w) * sky + w * ground


def horizon_image(
    camera: Camera,
    attitude: Attitude,
    mount: Mount | None = None,
    dip_rad: float = 0.0,
    seed: int = 0,
    contrast: float = 0.35,
    noise: float = 0.01,
) -> np.ndarray:
    """A 16-bit monochrome image (height, width): sky brighter than ground, the edge where the true
    horizon of ``attitude`` is (``dip_rad`` below the horizontal); ``contrast`` and ``noise`` in
    full-scale units, the texture and noise from ``seed``."""
    gen = rng(seed, "synthetic-image")
    below = below_horizon(camera, camera_down(attitude, mount or Mount()), dip_rad)
    img = levels(camera, below, gen, contrast) + noise * gen.standard_normal(below.shape)
    return (np.clip(img, 0, 1) * 65535).astype(np.uint16)
