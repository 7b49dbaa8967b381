"""One renderer interface: a spec in, per frame linear radiance, a sky mask and depth out.

A renderer builds its scene once (:meth:`Renderer.from_spec`) and then renders poses. Everything
after it (the warp to the camera's distorted image, the sensor, the PNG writer, checksums, the
picture check, resume) is shared and renderer-blind: ``render.worker`` drives any registered
renderer through ``render.frame_output``. A renderer that draws the camera's own geometry
(distortion included) says so with :attr:`Radiance.in_camera`, and the warp is skipped.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.warp import Overscan, overscan_for
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.spec import SequenceSpec

# name -> "module:Class"; modules are imported only when their renderer is used (bpy, mitsuba).
REGISTRY: dict[str, str] = {
    "blender": "horizon_bench.render.blender.renderer:BlenderRenderer",
    "mitsuba": "horizon_bench.render.mitsuba.renderer:MitsubaRenderer",
    "analytic": "horizon_bench.render.analytic:AnalyticRenderer",
}


@dataclass(frozen=True)
class Pose:
    """The true pose of one item: frame and camera name (the seed key), camera position (NED, m),
    world-from-body rotation and the camera's true mount on the body."""

    frame: int
    camera: str
    position_ned: np.ndarray
    world_from_body: np.ndarray
    mount: Mount

    @property
    def seed_key(self) -> tuple[int, str]:
        return (self.frame, self.camera)


@dataclass(frozen=True)
class Radiance:
    """One render: linear RGB (H, W, 3) float32, sky (H, W) bool (True where a ray hit nothing) and
    depth (H, W) float32 along the ray (any value on sky pixels), top row first. ``in_camera``:
    already the camera's image (its size and distortion); otherwise the pinhole overscan given."""

    rgb: np.ndarray
    sky: np.ndarray
    depth: np.ndarray
    in_camera: bool = False


class Renderer(ABC):
    """A renderer: built once per spec, then one :meth:`render` per item."""

    name: str = ""

    @classmethod
    @abstractmethod
    def from_spec(cls, spec: SequenceSpec, quality: dict[str, Any], root: Path | None = None,
                  threads: int = 0) -> Renderer:  # fmt: skip
        """The scene for ``spec``; ``quality`` the renderer's settings (samples, denoise, ...),
        ``root`` the sequence directory (for per-sequence caches), ``threads`` 0 for all cores."""

    @classmethod
    @abstractmethod
    def info(cls) -> dict[str, str]:
        """sequence.json's ``renderer``: name, version (and anything else that decides the pixels)."""

    def view(self, camera: Camera) -> Overscan:
        """The pinhole overscan this renderer draws for ``camera`` (the warp's input)."""
        return overscan_for(camera)

    @abstractmethod
    def render(self, pose: Pose, view: Overscan) -> Radiance:
        """Render one item at ``pose`` through ``view``."""


def renderer_class(name: str) -> type[Renderer]:
    """The registered renderer ``name``, or one clear error naming the choices."""
    target = REGISTRY.get(name)
    if target is None:
        raise HorizonBenchError(f"--renderer {name!r} is not available; choose one of {', '.join(REGISTRY)}")
    module, cls = target.split(":")
    return getattr(importlib.import_module(module), cls)


def make_renderer(name: str, spec: SequenceSpec, quality: dict[str, Any] | None = None, root: Path | None = None,
                  threads: int = 0) -> Renderer:  # fmt: skip
    return renderer_class(name).from_spec(spec, dict(quality or {}), root=root, threads=threads)


def renderer_info(name: str) -> dict[str, str]:
    return renderer_class(name).info()
