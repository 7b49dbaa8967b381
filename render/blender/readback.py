"""Reading a Cycles render back: the multilayer EXR Blender writes, as numpy arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from horizon_bench.render.exr import find_channel, read_layers

SKY_DEPTH = 1e9  # depth beyond this is sky: Cycles writes 1e10 where a ray hits nothing
NO_HIT_DEPTH = 1e10
# Objects of this pass index are cloud (render.blender.clouds): Cycles writes the index and depth
# of the first surface whose alpha reaches the view layer's threshold (render.clouds.SKY_OPACITY).
CLOUD_PASS_INDEX = 7
# Cycles writes no label at all for a camera path that bounces off a thin cloud edge before it
# meets such a surface (that reads as sky): with clouds, the labels come from a pass of their own,
# one unjittered sample per pixel centre with each cloud material's LABELS_NODE at 1 (opacity 0 or
# 1 by the sky rule), as Mitsuba's labels pass. The scene lists those materials under CLOUD_MATERIALS.
CLOUD_MATERIALS = "hb_cloud_materials"
LABELS_NODE = "hb-labels"


def render_still(bpy, scene, path: Path) -> None:
    """Render ``scene`` to the EXR ``path``; with clouds, their labels pass to :func:`labels_path`."""
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    materials = [bpy.data.materials[n] for n in scene.get(CLOUD_MATERIALS, [])]
    if not materials:
        return
    c = scene.cycles
    saved = (c.samples, c.max_bounces, c.filter_width)
    c.samples, c.max_bounces, c.filter_width = 1, 0, 0.01
    for m in materials:
        m.node_tree.nodes[LABELS_NODE].outputs[0].default_value = 1.0
    try:
        scene.render.filepath = str(labels_path(path))
        bpy.ops.render.render(write_still=True)
    finally:
        for m in materials:
            m.node_tree.nodes[LABELS_NODE].outputs[0].default_value = 0.0
        c.samples, c.max_bounces, c.filter_width = saved
        scene.render.filepath = str(path)


def labels_path(path: Path) -> Path:
    """Where :func:`render_still` puts the labels pass of the render at ``path``."""
    return Path(path).with_name(Path(path).stem + "-labels.exr")


def read_rgb(path: Path) -> np.ndarray:
    """Linear RGB (H, W, 3), top row first."""
    layers = read_layers(path)
    return np.stack([find_channel(layers, f"Combined.{c}") for c in "RGB"], -1)


def read_rgb_depth(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Linear RGB (H, W, 3) and depth (H, W), float32, top row first; a pixel whose first opaque
    enough hit is cloud reads as a ray that hit nothing (clouds are sky in the mask)."""
    layers = read_layers(path)
    rgb = np.stack([find_channel(layers, f"Combined.{c}") for c in "RGB"], -1)
    labels = labels_path(path)
    if labels.is_file():
        layers = read_layers(labels)
    depth = find_channel(layers, "Depth.Z", ".Z").astype(np.float32)
    index = [v for k, v in layers.items() if k.endswith(("Object Index.X", "IndexOB.X"))]  # Blender 5, 4
    if index:
        depth = np.where(np.rint(index[0]) == CLOUD_PASS_INDEX, np.float32(NO_HIT_DEPTH), depth)
    return rgb.astype(np.float32), depth
