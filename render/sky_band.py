"""The sky near the horizon, made to behave like a clear real sky (renderer-independent).

Physical sky models tabulate radiance by elevation; read at a low flight altitude, Blender 5.0's
models darken the last degree or two above their horizon, most away from the sun, a band real
clear skies do not show (there the horizon is the brightest part of the sky, whitened by the long
path through the air). A renderer samples its sky model on a band of elevations around the
horizon (:data:`BAND_DEG`, every :data:`ROW_DEG`), and this module turns it into

- a *gain* per direction that, times the model, keeps the sky from getting darker towards the
  horizon below :data:`FLOOR_TOP_DEG`: each elevation takes the brightest value between it and
  that top, azimuth by azimuth (a running maximum, so the sky stays continuous);
- the *path radiance* per azimuth, the corrected sky at the horizontal: the radiance a long hazy
  path tends to. Haze fades distant ground towards it, ``L = L_ground T + L_path (1 - T)``, so
  over the finite distance to the ground the ground stays darker than the sky just above it.

Images use the equirectangular layout of environment maps: columns are azimuths (column centre
``j`` at ``u = (j + 0.5) / W``, direction ``atan2(y, x) = 2 pi (0.5 - u)`` in a z-up world), rows
are elevations from the bottom (row centre ``i`` at ``-90 + (i + 0.5) 180 / H`` degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.images import LUMA

BAND_DEG = (-6.0, 6.0)
ROW_DEG = 0.1
COLUMNS = 1024
FLOOR_TOP_DEG = 3.0
SUN_KEEP_DEG = 1.5  # the sun's disc and aureole keep the model's own values


def band_rows() -> int:
    """Rows of the sampled band."""
    return round((BAND_DEG[1] - BAND_DEG[0]) / ROW_DEG)


def band_elevations_deg() -> np.ndarray:
    """Elevation (degrees) of each row centre of the band, bottom row first."""
    return BAND_DEG[0] + (np.arange(band_rows()) + 0.5) * ROW_DEG


def column_directions(columns: int = COLUMNS) -> np.ndarray:
    """Unit horizontal directions (W, 2) (x, y in the z-up world) of the column centres."""
    u = (np.arange(columns) + 0.5) / columns
    phi = 2.0 * math.pi * (0.5 - u)
    return np.stack([np.cos(phi), np.sin(phi)], -1)


@dataclass(frozen=True)
class SkyBand:
    """Corrections derived from a sampled band: ``gain`` (full-sphere rows, H x W) and
    ``path_radiance`` (W, 3), linear RGB per azimuth."""

    gain: np.ndarray
    path_radiance: np.ndarray


def correct(band_rgb: np.ndarray, sun_dir_z_up: np.ndarray, full_rows: int | None = None) -> SkyBand:
    """The gain and path radiance from the model's radiance on the band (rows x W x 3, bottom
    row first). ``sun_dir_z_up`` is the unit direction to the sun (x, y, z up)."""
    band = np.asarray(band_rgb, dtype=np.float64)
    rows, cols = band.shape[:2]
    if rows != band_rows():
        raise ValueError(f"the band has {rows} rows; expected {band_rows()}")
    elev = np.radians(band_elevations_deg())
    hor = column_directions(cols)
    dirs = np.concatenate(
        [np.cos(elev)[:, None, None] * hor[None, :, :], np.broadcast_to(np.sin(elev)[:, None, None], (rows, cols, 1))],
        -1,
    )
    near_sun = dirs @ np.asarray(sun_dir_z_up, float) > math.cos(math.radians(SUN_KEEP_DEG))
    lum = band @ LUMA
    top = int(np.searchsorted(band_elevations_deg(), FLOOR_TOP_DEG))
    # Running maximum from the top of the floor down, on luminance, never taking the sun's disc.
    source = np.where(near_sun, -np.inf, lum)[:top][::-1]
    running = np.maximum.accumulate(source, axis=0)[::-1]
    target = lum.copy()
    target[:top] = np.where(near_sun[:top], lum[:top], np.maximum(lum[:top], running))
    with np.errstate(divide="ignore", invalid="ignore"):
        gain_band = np.where(lum > 0, target / lum, 1.0)
    full = full_rows or round(180.0 / ROW_DEG)
    gain = np.ones((full, cols))
    first = round((BAND_DEG[0] + 90.0) / ROW_DEG)
    gain[first : first + rows] = gain_band
    # Path radiance: the corrected sky at the horizontal, colour kept, per azimuth.
    at0 = int(np.searchsorted(band_elevations_deg(), 0.0))
    lo, hi = at0 - 1, at0
    w = (0.0 - band_elevations_deg()[lo]) / ROW_DEG
    corrected = band * gain_band[..., None]
    path = (1.0 - w) * corrected[lo] + w * corrected[hi]
    return SkyBand(gain.astype(np.float32), path.astype(np.float32))


def sun_direction(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """Unit direction to the sun in the z-up world (x east, y north), azimuth clockwise from north."""
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])


def texel_grid(
    height: int, width: int, top_deg: float = 90.0, bottom_deg: float = -90.0
) -> tuple[np.ndarray, float, np.ndarray]:
    """An equirectangular map's rows (its top row at elevation ``top_deg``, its bottom row at
    ``bottom_deg``, row edges evenly spaced; a full map is top row first, unlike the band): each
    row centre's elevation (H,) in radians, the row height in radians, and each row's texel solid
    angle ``cos(elevation) d_elevation d_azimuth`` (H,) in steradians."""
    step = math.radians(top_deg - bottom_deg) / height
    el = math.radians(top_deg) - (np.arange(height) + 0.5) * step
    return el, step, np.cos(el) * step * (2.0 * math.pi / width)


def horizontal_irradiance(radiance: np.ndarray, top_deg: float = 90.0, bottom_deg: float = -90.0) -> np.ndarray:
    """The irradiance (3,) on an upward-facing horizontal surface from an equirectangular map of
    radiance (H, W, 3), its top row at elevation ``top_deg`` and its bottom row at ``bottom_deg``
    (row edges evenly spaced): the sum over the texels above the horizontal of radiance times
    ``sin(elevation)`` times the texel's solid angle ``cos(elevation) d_elevation d_azimuth``. A texel
    keeps its energy wherever the sun's disc falls in it (the renderers' bakes average samples)."""
    rgb = np.asarray(radiance, np.float64)
    h, w = rgb.shape[:2]
    el, step, _ = texel_grid(h, w, top_deg, bottom_deg)
    # sin(elevation) times the texel's solid angle, in the order of operations the published
    # cloud renders were made with (a reordering moves the last bits).
    weight = np.where(el > 0.0, np.sin(el) * np.cos(el), 0.0) * step * (2.0 * math.pi / w)
    return np.einsum("h,hwc->c", weight, rgb)
