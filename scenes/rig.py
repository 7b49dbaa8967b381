"""A rig: several named cameras, each with its mount on the airframe."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.scenes.attitude import Attitude, Mount, world_down_in_camera
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera


@dataclass(frozen=True)
class Rig:
    """Cameras by name, in a fixed order."""

    cameras: tuple[Calibration, ...]

    def __post_init__(self) -> None:
        if not self.cameras:
            raise InvalidParameterError("rig.cameras", [], "needs at least one camera")
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise InvalidParameterError("rig.cameras", names, "camera names must be unique")

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.cameras]

    def __getitem__(self, name: str) -> Calibration:
        for c in self.cameras:
            if c.name == name:
                return c
        raise KeyError(name)

    def down_vectors(self, attitude: Attitude) -> dict[str, np.ndarray]:
        """World down in each camera's frame for one aircraft attitude."""
        r_wb = attitude.world_from_body()
        return {c.name: world_down_in_camera(r_wb, c.mount.body_from_camera()) for c in self.cameras}


def side_by_side_rig(camera: Camera, overlap_deg: float, count: int = 2) -> Rig:
    """``count`` identical forward cameras fanned out in yaw so neighbours overlap by ``overlap_deg``.

    The paper's rig is two 60 deg cameras with 5 deg overlap: mount yaws -27.5 and +27.5 deg.
    """
    hfov = camera.fov_deg()[0]
    step = hfov - overlap_deg
    yaws = (np.arange(count) - (count - 1) / 2.0) * step
    return Rig(tuple(Calibration(camera, Mount(yaw_deg=float(y)), f"cam{i}") for i, y in enumerate(yaws)))
