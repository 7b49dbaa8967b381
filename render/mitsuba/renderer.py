"""Mitsuba 3 behind ``render.base.Renderer``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from horizon_bench.render.base import Pose, Radiance, Renderer
from horizon_bench.render.warp import Overscan
from horizon_bench.scenes.spec import SequenceSpec


class MitsubaRenderer(Renderer):
    name = "mitsuba"

    def __init__(self, scene) -> None:
        self.scene = scene

    @classmethod
    def from_spec(cls, spec: SequenceSpec, quality: dict[str, Any], root: Path | None = None,
                  threads: int = 0) -> MitsubaRenderer:  # fmt: skip
        from horizon_bench.render.mitsuba.scene import MitsubaScene, Quality
        from horizon_bench.render.mitsuba.sky import load_sky

        return cls(MitsubaScene(spec, load_sky(root, spec), Quality(**quality), threads, root=root))

    @classmethod
    def info(cls) -> dict[str, str]:
        from horizon_bench.render.mitsuba import renderer_info

        return renderer_info()

    def render(self, pose: Pose, view: Overscan) -> Radiance:
        self.scene.set_pose(pose.position_ned, pose.world_from_body, pose.mount)
        rgb, depth = self.scene.render(view, pose.seed_key)
        return Radiance(rgb, depth <= 0.0, depth, in_camera=self.scene.in_camera(view))
