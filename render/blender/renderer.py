"""Blender (Cycles) behind ``render.base.Renderer``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from horizon_bench.render.base import Pose, Radiance, Renderer
from horizon_bench.render.blender.quality import Quality
from horizon_bench.render.blender.readback import SKY_DEPTH
from horizon_bench.render.warp import Overscan
from horizon_bench.scenes.spec import SequenceSpec

# How this project builds Blender's scene, in sequence.json's ``renderer``: bumped whenever a
# change here alters the pixels, so a resumed render never mixes images of two revisions.
# 2: the haze's emission left Cycles' light sampling (render/blender/materials.py).
# 3: the buildings' faces point outwards and are shaded flat (render/ground_mesh.py). 4: one
# relief for the flight, trees and clouds. 5: the sea's resolved waves and whitecaps
# (render/wave_texture.py), the camera's exposure in steps of render.exposure.EV_STEP. 6: the
# haze on camera rays only (render/blender/materials.py haze), the clouds' bases shine with the
# light diffused through them (render/clouds.py underside_radiance).
SCENE_REVISION = "6"


class BlenderRenderer(Renderer):
    name = "blender"

    def __init__(self, scene) -> None:
        self.scene = scene

    @classmethod
    def from_spec(cls, spec: SequenceSpec, quality: dict[str, Any], root: Path | None = None,
                  threads: int = 0) -> BlenderRenderer:  # fmt: skip
        from horizon_bench.render.blender.scene import BlenderScene

        return cls(BlenderScene(spec, Quality(**quality), threads=threads, root=root))

    @classmethod
    def info(cls) -> dict[str, str]:
        from horizon_bench.render.blender import blender_version

        return {"name": "blender", "version": blender_version(), "scene_revision": SCENE_REVISION}

    def render(self, pose: Pose, view: Overscan) -> Radiance:
        self.scene.set_camera(view)
        self.scene.set_pose(pose.position_ned, pose.world_from_body, pose.mount)
        rgb, depth = self.scene.render(pose.seed_key)
        return Radiance(rgb, depth > SKY_DEPTH, depth)
