"""``render.sun_disc``: the sun taken out of a sky map keeps the sky's energy and leaves it smooth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from horizon_bench.render import sky_band
from horizon_bench.render.sun_disc import split_sun, texel_directions


def _sky(h: int = 180, w: int = 360, elevation_deg: float = 40.0, azimuth_deg: float = 200.0, flux: float = 800.0):
    """A smooth sky brightening towards the horizon, and a sun of ``flux`` (normal to it) in the one
    texel nearest the given direction; the sun's direction is that texel's centre."""
    dirs, solid = texel_directions(h, w)
    el = np.arcsin(dirs[..., 2])
    sky = np.stack([3.0 - np.abs(np.sin(el)), 2.0 + 0.0 * el, 1.0 + np.cos(el)], axis=-1)
    sun = sky_band.sun_direction(elevation_deg, azimuth_deg)
    i, j = np.unravel_index(np.argmax(dirs @ sun), (h, w))
    sky[i, j] += np.array([flux, 0.9 * flux, 0.7 * flux]) / solid[i]
    return sky, dirs[i, j] if elevation_deg > 0.0 else sun, (i, j)


def test_texel_directions_follow_the_sky_bands_layout():
    dirs, solid = texel_directions(90, 180)
    assert np.allclose(np.linalg.norm(dirs, axis=-1), 1.0)
    assert dirs[0, 0, 2] > 0.999 and dirs[-1, 0, 2] < -0.999  # the top row at the zenith
    # azimuth atan2(y, x) = 2 pi (0.5 - u): the map's centre column looks along +x
    assert np.allclose(dirs[45, 90, :2] / np.linalg.norm(dirs[45, 90, :2]), [1.0, 0.0], atol=0.02)
    assert math.isclose(solid.sum() * 180, 4.0 * math.pi, rel_tol=1e-3)


def test_the_sun_keeps_its_energy_and_the_sky_loses_its_disc():
    sky, sun, (i, j) = _sky()
    split = split_sun(sky, sun)
    flux = np.array([800.0, 720.0, 560.0])
    # The whole excess over the sky behind it (the median of the ring, here the smooth sky itself
    # within a few percent) becomes the sun's irradiance.
    assert np.allclose(split.irradiance, flux, rtol=0.005)
    np.testing.assert_allclose(split.direction, sun)
    # Energy: the horizontal irradiance of the sky left plus the sun's is the map's own.
    total = sky_band.horizontal_irradiance(split.sky) + split.irradiance * sun[2]
    np.testing.assert_allclose(total, sky_band.horizontal_irradiance(sky), rtol=1e-6)
    # The disc is gone: the texel is back to the sky around it, and nothing else moved much.
    assert np.all(split.sky[i, j] < 1.05 * sky[i, j + 3])
    far = np.ones(sky.shape[:2], bool)
    far[i - 6 : i + 7, j - 6 : j + 7] = False
    np.testing.assert_array_equal(split.sky[far], sky[far].astype(np.float32))


def test_a_map_without_a_disc_is_left_as_it_is():
    sky, sun, _ = _sky(flux=0.0)
    split = split_sun(sky, sun)
    assert np.all(split.irradiance < 0.01 * 2.0 * math.pi)  # no more than the sky's own ripple
    np.testing.assert_allclose(split.sky, sky, rtol=0.02)


@pytest.mark.parametrize("elevation", [-5.0, 0.0])
def test_a_sun_at_or_below_the_horizontal_lights_nothing(elevation):
    sky, sun, _ = _sky(elevation_deg=elevation)
    split = split_sun(sky, sun)
    assert np.all(split.irradiance == 0.0)
    np.testing.assert_array_equal(split.sky, sky.astype(np.float32))
