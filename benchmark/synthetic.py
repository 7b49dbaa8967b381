"""Images made from the analytic truth, without a renderer: a sky brighter than a textured ground,
meeting at the exact (anti-aliased) horizon. For detector tests and for timing detectors, where
what matters is that the horizon is where the labels say. The same pictures, as a renderer of
sequences (``generate --renderer analytic``), are ``render.analytic``."""

from __future__ import annotations

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render.analytic import below_horizon, levels
from horizon_bench.scenes.attitude import Attitude, Mount, camera_down
from horizon_bench.scenes.camera import Camera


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
    below = below_horizon(camera, camera_down(attitude, mount or Mount()), dip_rad)
    img = levels(camera, below, gen, contrast) + noise * gen.standard_normal(below.shape)
    return (np.clip(img, 0, 1) * 65535).astype(np.uint16)
