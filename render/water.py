"""Open water's optics and waves, one definition for every renderer: the wind of a sea state, its
wave spectrum (Pierson and Moskowitz), its total slope variance (Cox and Munk) and its whitecap
coverage (Monahan and O'Muircheartaigh)."""

from __future__ import annotations

import math

WATER_IOR = 1.333
WATER_COLOR = (0.02, 0.045, 0.06)
# Whitecap foam's effective reflectance in the visible (fresh and ageing foam together; Koepke 1984
# measured 0.22 over whole whitecaps, fresh dense foam reflects 0.5-0.6).
FOAM_ALBEDO = (0.45, 0.46, 0.46)
GRAVITY_MPS2 = 9.81
# The lightest wind the spectrum is defined for (m/s): sea state 0 is glassy, not undefined.
MIN_WIND_MPS = 1.0


def wind_mps(sea_state: int) -> float:
    """Wind speed (m/s) for a sea state: about 2.5 m/s per step."""
    return 2.5 * sea_state


def slope_alpha(sea_state: int) -> float:
    """GGX alpha (the rms slope) from Cox and Munk's wind-driven slope variance ``0.003 + 0.00512 U``."""
    return math.sqrt(mean_square_slope(sea_state))


def mean_square_slope(sea_state: int) -> float:
    """Cox and Munk's total mean square slope of the sea surface, ``0.003 + 0.00512 U`` (U in m/s)."""
    return 0.003 + 0.00512 * wind_mps(sea_state)


def water_roughness(sea_state: int, resolved_mss: float = 0.0) -> float:
    """The principled BSDF's roughness (Blender's and Mitsuba's, the square root of GGX alpha) of
    the slopes finer than the wave tile: Cox and Munk's total less ``resolved_mss``, the mean
    square slope the tile's normals already carry (kept at least a tenth of the total)."""
    mss = mean_square_slope(sea_state)
    return math.sqrt(math.sqrt(max(mss - resolved_mss, 0.1 * mss)))


def peak_wavenumber(sea_state: int) -> float:
    """The wave spectrum's peak wavenumber (rad/m): a fully developed sea's peak frequency
    ``0.877 g / U`` (Pierson and Moskowitz) through deep water's ``k = w^2 / g``."""
    u = max(wind_mps(sea_state), MIN_WIND_MPS)
    return (0.877 * GRAVITY_MPS2 / u) ** 2 / GRAVITY_MPS2


def whitecap_coverage(sea_state: int) -> float:
    """The share of the sea covered by whitecaps, ``3.84e-6 U^3.41`` (Monahan and O'Muircheartaigh
    1980, U in m/s), at most 0.2: about 1 % at sea state 4, 2 % at 5."""
    return min(0.2, 3.84e-6 * wind_mps(sea_state) ** 3.41)
