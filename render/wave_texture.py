"""The sea's wave normals as a seeded, periodic normal-map tile (numpy), for renderers without
procedural bump nodes: the same waves as ``render.blender.materials.water``'s.

The wave height is noise in [0, 1] of base frequency ``render.water.wave_frequency_per_m``, octaves
of twice the frequency at half the amplitude (random cosines of whole periods of the tile, so it
repeats seamlessly); its normal is a bump of unit distance, ``normalize(-dh/dx, -dh/dy, 1)``,
mixed into the flat surface's by ``render.water.wave_bump_strength``, as Blender's Bump node does.
Octaves finer than four texels of the tile are left out (they would alias).
"""

from __future__ import annotations

import math

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render.water import WAVE_OCTAVES, wave_bump_strength, wave_frequency_per_m

BASE_PERIODS = 8  # base waves per tile side
TEXELS = 1024
WAVES_PER_OCTAVE = 8


def wave_tile_m(sea_state: int, multiple_of_m: float | None = None) -> float:
    """The side (m) of the repeating wave tile; with ``multiple_of_m`` the nearest side that
    divides it, so the waves repeat in step with another tile of that size."""
    side = BASE_PERIODS / wave_frequency_per_m(sea_state)
    if multiple_of_m is None:
        return side
    return multiple_of_m / max(1, round(multiple_of_m / side))


def wave_normals(sea_state: int, seed: int, tile_m: float, texels: int = TEXELS) -> np.ndarray:
    """Tangent-space normals (texels, texels, 3) of the waves over a tile of ``tile_m`` metres,
    encoded ``(n + 1) / 2`` as normal maps are, float32; axis 1 (columns) is u (x east), axis 0
    (rows) v (y north), row 0 at v = 0, z up."""
    gen = rng(seed, "terrain", "waves")
    periods = tile_m * wave_frequency_per_m(sea_state)
    y, x = (np.mgrid[0:texels, 0:texels] + 0.5) / texels  # tile units
    height = np.zeros((texels, texels))
    gx, gy = np.zeros_like(height), np.zeros_like(height)
    for o in range(WAVE_OCTAVES):
        cycles = periods * 2**o
        if cycles > texels / 4:
            break
        amp = 0.5**o
        for _ in range(WAVES_PER_OCTAVE):
            theta = gen.uniform(0.0, 2.0 * math.pi)
            k = np.round(cycles * np.array([math.cos(theta), math.sin(theta)]))
            if not k.any():
                k = np.array([1.0, 0.0])
            phase = 2.0 * math.pi * (k[0] * x + k[1] * y) + gen.uniform(0.0, 2.0 * math.pi)
            height += amp * np.cos(phase)
            s = amp * np.sin(phase)
            gx -= s * (2.0 * math.pi * k[0] / tile_m)
            gy -= s * (2.0 * math.pi * k[1] / tile_m)
    # Height 0.5 + 0.5 sum / max|sum| in [0, 1], like a normalized noise; its gradient per metre.
    norm = 0.5 / np.abs(height).max()
    bump = np.stack([-gx * norm, -gy * norm, np.ones_like(gx)], -1)
    bump /= np.linalg.norm(bump, axis=-1, keepdims=True)
    s = wave_bump_strength(sea_state)
    n = s * bump + (1.0 - s) * np.array([0.0, 0.0, 1.0])
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return (0.5 * (n + 1.0)).astype(np.float32)
