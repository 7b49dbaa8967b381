"""Terrain relief: the one definition of the ground's height field, used by every renderer.

``height_m(spec, seed, east_m, north_m)`` is a sum of seeded, randomly oriented cosine waves in
octaves starting at wavelength ``relief_scale_m``, between 0 and ``2 relief_height_m`` above the
datum. It is a function of world position only, so every frame and camera sees the same hills;
``relief_z_m`` places them on the curved earth as each renderer draws it.
"""

from __future__ import annotations

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.spec import TerrainSpec

OCTAVES = 4
WAVES_PER_OCTAVE = 6


def _waves(spec: TerrainSpec, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    gen = rng(seed, "terrain", "relief")
    n = OCTAVES * WAVES_PER_OCTAVE
    octave = np.repeat(np.arange(OCTAVES), WAVES_PER_OCTAVE)
    wavelength = spec.relief_scale_m / 2.0**octave * gen.uniform(0.7, 1.3, n)
    theta = gen.uniform(0.0, 2 * np.pi, n)
    k = 2 * np.pi / wavelength
    amp = 0.5**octave * gen.uniform(0.5, 1.0, n)
    amp *= spec.relief_height_m / amp.sum()  # |sum of waves| <= relief_height_m
    return k * np.cos(theta), k * np.sin(theta), gen.uniform(0.0, 2 * np.pi, n), amp


def height_m(spec: TerrainSpec, seed: int, east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
    """Ground height above the datum (m) at world positions; zero when the terrain has no relief."""
    e = np.asarray(east_m, float)
    n = np.asarray(north_m, float)
    if spec.relief_height_m == 0.0 or spec.kind == "sea":
        return np.zeros(np.broadcast(e, n).shape)
    ke, kn, phase, amp = _waves(spec, seed)
    arg = e[..., None] * ke + n[..., None] * kn + phase
    # Shifted up so the ground never dips below the datum: heights lie in [0, 2 x relief].
    return np.cos(arg) @ amp + spec.relief_height_m


def relief_z_m(
    height: np.ndarray, east_m: np.ndarray, north_m: np.ndarray, camera_en: np.ndarray, earth: Earth
) -> np.ndarray:
    """Heights (m) at which a renderer draws the relief for a camera whose foot is at world
    ``camera_en`` (east, north; m): ``height`` (m above the datum at world ``east_m``, ``north_m``)
    lowered by the earth's curvature drop at its horizontal distance from the camera.

    The earth is drawn as a cap tangent under the camera, so the drop follows the camera; the
    height above the earth's surface does not, and the hills are the same in every frame. Where
    they stand above the geometric horizon, the picture's skyline is theirs (``scenes.skyline``).
    """
    c = np.asarray(camera_en, float)
    dist = np.hypot(np.asarray(east_m, float) - c[0], np.asarray(north_m, float) - c[1])
    return np.asarray(height, float) - earth.drop_m(dist)
