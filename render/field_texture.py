"""The land's albedo as a seeded, periodic texture tile (numpy), for renderers without
procedural textures: the same recipe as ``render.blender.scene``'s fields.

Fields are Voronoi cells of ``field_size_m`` (one jittered seed point per grid cell) with random
albedo in ``0.1 (1 -/+ field_contrast)`` (vegetation reflects about a tenth of visible light),
times a fine grain of +-6 %, with large dark patches of woodland on ``mixed`` and ``hills``
terrain, tinted green. The tile repeats every ``FIELDS_PER_TILE`` fields in both directions.
"""

from __future__ import annotations

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.spec import TerrainSpec
from scipy.spatial import cKDTree

FIELDS_PER_TILE = 96
WOODS_PERIOD_FIELDS = 12
TEXELS = 1024
TINT = np.array([0.9, 1.05, 0.6])
WOODS_ALBEDO = 0.06


def _periodic_noise(gen: np.random.Generator, n: int, periods: int, octaves: int = 3) -> np.ndarray:
    """Smooth noise in [0, 1] on an n x n periodic grid: random cosines of whole periods."""
    y, x = np.mgrid[0:n, 0:n] / n
    out = np.zeros((n, n))
    for o in range(octaves):
        for _ in range(6):
            k = gen.integers(-periods * 2**o, periods * 2**o + 1, 2)
            out += 0.5**o * np.cos(2 * np.pi * (k[0] * x + k[1] * y) + gen.uniform(0, 2 * np.pi))
    return 0.5 + 0.5 * out / np.abs(out).max()


def tile_size_m(terrain: TerrainSpec) -> float:
    """The side of the repeating tile in metres."""
    return FIELDS_PER_TILE * terrain.field_size_m


def field_albedo(terrain: TerrainSpec, seed: int, texels: int = TEXELS) -> np.ndarray:
    """Linear RGB albedo (texels, texels, 3), float32; row 0 at the tile's v = 0."""
    gen = rng(seed, "terrain", "texture", "tile")
    n = FIELDS_PER_TILE
    cells = (np.stack(np.mgrid[0:n, 0:n], -1).reshape(-1, 2) + gen.uniform(0, 1, (n * n, 2))) / n
    value = gen.uniform(0.0, 1.0, n * n)
    y, x = (np.mgrid[0:texels, 0:texels] + 0.5) / texels
    _, nearest = cKDTree(cells, boxsize=1.0).query(np.stack([y.ravel(), x.ravel()], -1) % 1.0, workers=-1)
    lo, hi = 0.1 * (1 - terrain.field_contrast), 0.1 * (1 + terrain.field_contrast)
    albedo = (lo + (hi - lo) * value[nearest]).reshape(texels, texels)
    albedo *= 0.94 + 0.12 * _periodic_noise(gen, texels, 4 * n)
    if terrain.kind in ("mixed", "hills"):
        woods = _periodic_noise(gen, texels, n // WOODS_PERIOD_FIELDS)
        mask = np.clip((woods - 0.52) / 0.04, 0.0, 1.0)
        albedo = albedo * (1 - mask) + WOODS_ALBEDO * mask
    return (albedo[..., None] * TINT).astype(np.float32)
