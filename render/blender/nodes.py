"""Small helpers for Blender node graphs and images."""

from __future__ import annotations

import numpy as np


def link(nt, a, b) -> None:
    nt.links.new(a, b)


def map_range(nt, value, lo: float, hi: float):
    """A node output rising from 0 at ``value`` = ``lo`` to 1 at ``hi``, clamped (a soft step)."""
    node = nt.nodes.new("ShaderNodeMapRange")
    node.inputs["From Min"].default_value = lo
    node.inputs["From Max"].default_value = hi
    link(nt, value, node.inputs["Value"])
    return node.outputs[0]


def float_image(bpy, name: str, values: np.ndarray):
    """A linear float image from (H, W) or (H, W, 3) values, bottom row first."""
    v = np.asarray(values, np.float32)
    rgb = np.repeat(v[..., None], 3, -1) if v.ndim == 2 else v
    h, w = rgb.shape[:2]
    img = bpy.data.images.new(name, width=w, height=h, alpha=True, float_buffer=True)
    img.colorspace_settings.name = "Non-Color"
    rgba = np.concatenate([rgb, np.ones((h, w, 1), np.float32)], -1)
    img.pixels.foreach_set(rgba.ravel())
    img.pack()
    return img
