"""Open water's optics and waves, one definition for every renderer."""

from __future__ import annotations

import math

WATER_IOR = 1.333
WATER_COLOR = (0.02, 0.045, 0.06)
# Octaves of the wave height's noise, each twice the frequency at half the amplitude (Blender's
# noise ``Detail`` counts the octaves after the first).
WAVE_OCTAVES = 9


def wind_mps(sea_state: int) -> float:
    """Wind speed (m/s) for a sea state: about 2.5 m/s per step."""
    return 2.5 * sea_state


def slope_alpha(sea_state: int) -> float:
    """GGX alpha (the rms slope) from Cox and Munk's wind-driven slope variance ``0.003 + 0.00512 U``."""
    return math.sqrt(0.003 + 0.00512 * wind_mps(sea_state))


def water_roughness(sea_state: int) -> float:
    """The principled BSDF's roughness (Blender's and Mitsuba's): the square root of GGX alpha."""
    return math.sqrt(slope_alpha(sea_state))


def wave_frequency_per_m(sea_state: int) -> float:
    """The waves' base spatial frequency (cycles per metre of the height noise): longer waves in more wind."""
    return 0.08 / (1.0 + 0.5 * sea_state)


def wave_bump_strength(sea_state: int) -> float:
    """How far the wave normals are mixed into the flat surface's (0 flat, 1 the full bump)."""
    return min(0.5, 0.02 + 0.04 * sea_state)
