"""The sun's disc taken out of a baked sky map, as a light of its own.

Blender's physical sky puts the sun into the environment map as a few texels some 10^4 times
brighter than the sky around them. A path tracer that samples such a map picks the sun or the
sky per light sample, and the two differ so much in brightness and colour that each shading
point's estimate jumps between them: at 4 samples per pixel that is most of the ground's noise.
Split off, the sun is a directional light that every shading point evaluates exactly (one shadow
ray), and the map that is left is smooth enough to sample with little noise. The energy is kept:
the map's excess over the surrounding sky, summed over the disc's solid angle, is the light's
irradiance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.render.sky_band import column_directions, texel_grid

# The disc's angular radius in the physical sky (Blender's ``sun_size`` default, 0.545 deg across),
# and how far past it a bake smears the disc: texels are averages over their area.
SUN_RADIUS_DEG = 0.2725
SMEAR_TEXELS = 2.5
RING_TEXELS = 2.0  # the width of the ring around the disc whose median stands for the sky behind it


@dataclass(frozen=True)
class SunSplit:
    """A sky map without its sun (H, W, 3), the sun's unit direction (x east, y north, z up) and its
    irradiance (3,) on a surface facing it, in the map's radiance units times steradians."""

    sky: np.ndarray
    direction: np.ndarray
    irradiance: np.ndarray


def texel_directions(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (H, W, 3) of a full equirectangular map's texel centres in the z-up world
    (its top row at the zenith, its columns ``render.sky_band.column_directions``), and each row's
    texel solid angle (H,) in steradians (``render.sky_band.texel_grid``)."""
    el, _, solid = texel_grid(height, width)
    horizontal = column_directions(width)
    ce = np.cos(el)[:, None]
    dirs = np.stack([ce * horizontal[None, :, 0], ce * horizontal[None, :, 1],
                     np.broadcast_to(np.sin(el)[:, None], (height, width))], axis=-1)  # fmt: skip
    return dirs, solid


def split_sun(radiance: np.ndarray, sun_dir: np.ndarray) -> SunSplit:
    """Take the sun's disc out of a full equirectangular sky map (H, W, 3+; top row at the zenith,
    :func:`texel_directions`) around the unit direction ``sun_dir`` (z up): every texel within the
    smeared disc keeps at most the median of the ring around it (per channel), and the excess, times
    each texel's solid angle, becomes the sun's irradiance. A sun at or below the horizontal gives
    zero irradiance and the map unchanged; a map without a disc gives about zero (the sky's own
    ripple inside the disc). Within a degree of the horizontal the ring reaches below it, where the
    map holds no sky, and the split is rough there."""
    rgb = np.array(radiance[..., :3], np.float32)
    h, w = rgb.shape[:2]
    sun = np.asarray(sun_dir, float) / np.linalg.norm(sun_dir)
    texel_deg = 180.0 / h
    inner = math.radians(SUN_RADIUS_DEG + SMEAR_TEXELS * texel_deg)
    outer = inner + math.radians(RING_TEXELS * texel_deg)
    if sun[2] <= 0.0:
        return SunSplit(rgb, sun, np.zeros(3))
    # Only the rows the ring can reach: the map is large (2048 x 1024) and the disc a few texels.
    el = math.asin(min(1.0, sun[2]))
    top = max(0, int((math.pi / 2.0 - el - outer) / math.pi * h) - 1)
    bottom = min(h, int((math.pi / 2.0 - el + outer) / math.pi * h) + 2)
    dirs, solid = texel_directions(h, w)
    angle = np.arccos(np.clip(dirs[top:bottom] @ sun, -1.0, 1.0))
    disc, ring = angle < inner, (angle >= inner) & (angle < outer)
    band = rgb[top:bottom]
    behind = np.median(band[ring], axis=0)
    excess = np.where(disc[..., None], np.maximum(band - behind, 0.0), 0.0)
    band -= excess
    irradiance = np.einsum("h,hwc->c", solid[top:bottom], excess.astype(np.float64))
    return SunSplit(rgb, sun, irradiance)
