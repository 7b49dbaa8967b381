"""The analytic renderer: pictures made from the exact truth, no scene and no path tracing.

A sky brighter than a softly textured ground, meeting at the exact horizon of the true pose
(anti-aliased over one pixel), drawn straight in the camera's own geometry (distortion included:
every pixel centre's ray from ``scenes.camera``), so the warp is skipped. No haze, clouds or
terrain: the step's contrast is the same everywhere. Fast and exact, for tests and for timing
detectors. Its levels come back as drawn only through the raw sensor at a fixed exposure (the
clean look); the default camera meters, tone-maps and compresses them as any scene's. The
levels and the geometry are ``scenes.synthetic``'s, which also draws stand-alone images.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.core.version import project_version
from horizon_bench.render.base import Pose, Radiance, Renderer
from horizon_bench.render.warp import Overscan
from horizon_bench.scenes.attitude import world_down_in_camera
from horizon_bench.scenes.horizon import below_horizon, ground_mask_of_rays
from horizon_bench.scenes.spec import SequenceSpec
from horizon_bench.scenes.synthetic import levels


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
        return {"name": "analytic", "version": project_version()}

    def render(self, pose: Pose, view: Overscan) -> Radiance:
        camera = view.camera
        g_cam = world_down_in_camera(pose.world_from_body, pose.mount.body_from_camera())
        altitude = float(-pose.position_ned[2])
        dip = self.earth.dip_rad(altitude)
        below = below_horizon(camera, g_cam, dip)
        gen = rng(self.spec.seed, "analytic", pose.frame, pose.camera)
        # Radiance that the sensor's exposure turns back into these levels (before vignetting).
        value = (levels(camera, below, gen) / 2.0**self.spec.rig.sensor.exposure_ev).astype(np.float32)
        rgb = np.repeat(value[..., None], 3, -1)
        rays = camera.pixel_rays()
        sky = ~ground_mask_of_rays(rays, g_cam, dip)
        cos_down = rays @ g_cam
        depth = np.where(sky, np.inf, altitude / np.maximum(cos_down, 1e-9)).astype(np.float32)
        return Radiance(rgb, sky, depth, in_camera=True)
