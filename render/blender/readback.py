"""Reading a Cycles render back: the multilayer EXR Blender writes, as numpy arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from horizon_bench.render.exr import find_channel, read_layers

SKY_DEPTH = 1e9  # depth beyond this is sky: Cycles writes 1e10 where a ray hits nothing


def render_still(bpy, scene, path: Path) -> None:
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)


def read_rgb(path: Path) -> np.ndarray:
    """Linear RGB (H, W, 3), top row first."""
    layers = read_layers(path)
    return np.stack([find_channel(layers, f"Combined.{c}") for c in "RGB"], -1)


def read_rgb_depth(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Linear RGB (H, W, 3) and depth (H, W), float32, top row first."""
    layers = read_layers(path)
    rgb = np.stack([find_channel(layers, f"Combined.{c}") for c in "RGB"], -1)
    depth = find_channel(layers, "Depth.Z", ".Z")
    return rgb.astype(np.float32), depth.astype(np.float32)
