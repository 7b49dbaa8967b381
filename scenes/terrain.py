"""Terrain relief: the one definition of the ground's height field, used by every renderer.

``height_m(spec, seed, east_m, north_m)`` is a sum of seeded, randomly oriented cosine waves in
octaves starting at wavelength ``relief_scale_m``, between 0 and ``2 relief_height_m`` above the
datum. It is a function of world position only, so every frame and camera sees the same hills.
"""

from __future__ import annotations

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.spec import TerrainSpec

OCTAVES = 4
WAVES_PER_OCTAVE = 6
HORIZON_MARGIN = 0.8  # hills stay below this share of the sightline to the horizon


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


def horizon_safe_scale(distance_m: np.ndarray, altitude_m: float, earth: Earth, relief_height_m: float) -> np.ndarray:
    """Factor in [0, 1] on the relief at horizontal ``distance_m`` from a camera at ``altitude_m``
    so that no hill rises above the camera's line of sight to the geometric horizon.

    That line (tangent to the earth) passes ``(d - D)^2 / 2R'`` above the datum at distance ``d``
    (``D`` the horizon distance; on a flat earth it stays at the camera's altitude). Hills are
    kept below ``HORIZON_MARGIN`` of it: the picture's skyline is then the labelled horizon, which
    the benchmark's truth assumes, while hills near the aircraft keep their full height.
    """
    d = np.asarray(distance_m, float)
    if relief_height_m <= 0.0:
        return np.ones_like(d)
    if earth.kind == "flat":
        clearance = np.full_like(d, altitude_m)
    else:
        gap = d - earth.horizon_distance_m(altitude_m)
        clearance = gap * gap / (2.0 * earth.effective_radius_m)
    return np.clip(HORIZON_MARGIN * clearance / (2.0 * relief_height_m), 0.0, 1.0)
