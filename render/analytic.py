"""The analytic renderer: pictures made from the exact truth, no scene and no path tracing.

A sky brighter than a softly textured ground, meeting at the exact horizon of the true pose
(anti-aliased over one pixel), drawn straight in the camera's own geometry (distortion included:
every pixel centre's ray from ``scenes.camera``), so the warp is skipped. No haze, clouds or
terrain: the step's contrast is the same everywhere. Fast and exact, for tests and for timing
detectors; ``benchmark.synthetic`` draws its stand-alone images with the same geometry.
"""

from __future__ import annotations

from importlib.metadata import version
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render.base import Pose, Radiance, Renderer
from horizon_bench.render.warp import Overscan
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SequenceSpec

SKY_LEVEL, CONTRAST, TEXTURE, TEXTURE_SIGMA_PX = 0.78, 0.35, 0.04, 6.0


def below_horizon(camera: Camera, g_cam: np.ndarray, dip_rad: float = 0.0) -> np.ndarray:
    """Per pixel centre, the angle (rad) of its ray below the horizon's cone (positive on the ground)."""
    rays = camera.pixel_rays()
    return np.arcsin(np.clip(rays @ np.asarray(g_cam, float), -1.0, 1.0)) - dip_rad


def ground_weight(below: np.ndarray, camera: Camera) -> np.ndarray:
    """The ground's share of each pixel: a one-pixel ramp centred on the exact horizon."""
    return np.clip(0.5 + below * camera.fy, 0.0, 1.0)


def levels(camera: Camera, below: np.ndarray, gen: np.random.Generator, contrast: float = CONTRAST) -> np.ndarray:
    """Full-scale levels in [0, 1]: the sky darkening upwards, the ground textured and darkening
    downwards, mixed at the horizon."""
    w = ground_weight(below, camera)
    sky = SKY_LEVEL - 0.25 * np.clip(-below, 0, None)
    texture = cv2.GaussianBlur(gen.standard_normal(below.shape).astype(np.float32), (0, 0), TEXTURE_SIGMA_PX)
    texture /= max(float(texture.std()), 1e-6)
    ground = SKY_LEVEL - contrast + TEXTURE * texture - 0.2 * np.clip(below, 0, None)
    return (1 - w) * sky + w * ground


class AnalyticRenderer(Renderer):
    name = "analytic"

    def __init__(self, spec: SequenceSpec) -> None:
        self.spec = spec
        self.earth = spec.world.model()

    @classmethod
    def from_spec(cls, spec: SequenceSpec, quality: dict[str, Any], root: Path | None = None,
                  threads: int = 0) -> AnalyticRenderer:  # fmt: skip
        return cls(spec)

    @classmethod
    def info(cls) -> dict[str, str]:
        return {"name": "analytic", "version": version("horizon-bench")}

    def render(self, pose: Pose, view: Overscan) -> Radiance:
        from horizon_bench.scenes.attitude import world_down_in_camera

        camera = view.camera
        g_cam = world_down_in_camera(pose.world_from_body, pose.mount.body_from_camera())
        altitude = float(-pose.position_ned[2])
        below = below_horizon(camera, g_cam, self.earth.dip_rad(altitude))
        gen = rng(self.spec.seed, "analytic", pose.frame, pose.camera)
        # Radiance that the sensor's exposure turns back into these levels (before vignetting).
        value = (levels(camera, below, gen) / 2.0**self.spec.rig.sensor.exposure_ev).astype(np.float32)
        rgb = np.repeat(value[..., None], 3, -1)
        sky = below <= 0.0
        cos_down = camera.pixel_rays() @ g_cam
        depth = np.where(sky, np.inf, altitude / np.maximum(cos_down, 1e-9)).astype(np.float32)
        return Radiance(rgb, sky, depth, in_camera=True)
