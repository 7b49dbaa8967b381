"""The horizon band correction of the sky model, on synthetic skies with a known answer."""

import math

import numpy as np
from horizon_bench.render import sky_band


def _band(profile) -> np.ndarray:
    """A band whose luminance follows ``profile(elevation_deg)`` in every azimuth (grey)."""
    el = sky_band.band_elevations_deg()
    lum = np.array([profile(e) for e in el])
    return np.repeat(np.repeat(lum[:, None, None], 64, 1), 3, 2)


def _rows(corr: sky_band.SkyBand) -> np.ndarray:
    first = round((sky_band.BAND_DEG[0] + 90.0) / sky_band.ROW_DEG)
    return corr.gain[first : first + sky_band.band_rows()]


def test_a_dark_band_above_the_horizon_is_filled_and_the_sky_above_kept():
    # Brightest at 1.75 deg, darker towards 0: what Blender's model does away from the sun.
    def profile(e):
        return 15.0 - 1.2 * abs(e - 1.75) if e >= 0 else 3.0

    band = _band(profile)
    corr = sky_band.correct(band, sun_direction := np.array([0.0, 0.0, 1.0]))
    assert sun_direction[2] == 1.0
    el = sky_band.band_elevations_deg()
    corrected = band[..., 0] * _rows(corr)
    below = el < sky_band.FLOOR_TOP_DEG
    # Below the floor's top: the brightest value between the elevation and the top, so never
    # darker towards the horizon; the peak (15 at 1.75 deg) carries down to every lower row.
    expected = np.array([max(profile(x) for x in el[(el >= e) & (el < sky_band.FLOOR_TOP_DEG)]) for e in el[below]])
    np.testing.assert_allclose(corrected[below, 0], expected, rtol=1e-6)
    assert np.all(np.diff(corrected[below, 0]) <= 1e-5)  # the gain is stored as float32
    np.testing.assert_allclose(_rows(corr)[~below], 1.0)
    # The path radiance is the corrected sky at the horizontal: the peak.
    np.testing.assert_allclose(corr.path_radiance, 15.0, rtol=1e-6)
    # Rows outside the band are untouched.
    assert corr.gain.shape == (round(180 / sky_band.ROW_DEG), 64)
    assert np.all(corr.gain[:100] == 1.0) and np.all(corr.gain[-100:] == 1.0)


def test_a_sky_already_brightest_at_the_horizon_is_left_as_it_is():
    band = _band(lambda e: 20.0 - 0.5 * e)
    corr = sky_band.correct(band, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(_rows(corr), 1.0)
    np.testing.assert_allclose(corr.path_radiance, 20.0, rtol=1e-6)


def test_the_sun_disc_near_the_horizon_keeps_its_own_values_and_does_not_spread_down():
    def profile(e):
        return 10.0 - 0.1 * abs(e)

    band = _band(profile)
    cols = band.shape[1]
    hor = sky_band.column_directions(cols)
    j = 5
    sun_el = 2.0
    el = sky_band.band_elevations_deg()
    band[np.argmin(np.abs(el - sun_el)), j] = 1e4  # the disc, one sample
    sun = np.array([math.cos(math.radians(sun_el)) * hor[j, 0], math.cos(math.radians(sun_el)) * hor[j, 1],
                    math.sin(math.radians(sun_el))])  # fmt: skip
    corr = sky_band.correct(band, sun)
    rows = _rows(corr)
    assert rows[np.argmin(np.abs(el - sun_el)), j] == 1.0
    # No row below the disc takes its brightness.
    assert (band[..., 0] * rows)[el < 0.5, j].max() < 20.0


def test_column_directions_follow_the_environment_map_layout():
    # u = 0.5 - atan2(y, x) / 2 pi: the first column centre looks almost along -x, turning towards -y.
    d = sky_band.column_directions(4)
    h = math.sqrt(0.5)
    np.testing.assert_allclose(d, [[-h, h], [h, h], [h, -h], [-h, -h]], atol=1e-12)


def test_horizontal_irradiance_of_a_uniform_sky_is_pi_times_its_radiance():
    # A uniform upper hemisphere of radiance L gives E = pi L; the lower half adds nothing (the sum
    # over rows is the midpoint rule: 1e-4 high at 64 rows).
    full = np.concatenate([np.full((64, 256, 3), 2.0), np.full((64, 256, 3), 50.0)])
    assert np.allclose(sky_band.horizontal_irradiance(full), 2.0 * math.pi, rtol=3e-4)
    upper = np.full((64, 256, 3), 2.0)
    assert np.allclose(sky_band.horizontal_irradiance(upper, 90.0, 0.0), 2.0 * math.pi, rtol=3e-4)


def test_horizontal_irradiance_of_a_sun_is_its_flux_times_the_sine_of_its_elevation():
    # One texel holding a sun of flux F (W m^-2 normal to it), at the texel's centre elevation e:
    # its radiance is F / (the texel's solid angle), and E = F sin(e).
    h, w = 360, 720
    i, j = 100, 37  # row 100 of 360 from the zenith: centre at 90 - 100.5 / 2 = 39.75 deg
    e = math.radians(90.0 - (i + 0.5) * 180.0 / h)
    solid = math.radians(180.0 / h) * (2.0 * math.pi / w) * math.cos(e)
    sky = np.zeros((h, w, 3))
    sky[i, j] = (1000.0 / solid, 500.0 / solid, 0.0)
    assert np.allclose(sky_band.horizontal_irradiance(sky), np.array([1000.0, 500.0, 0.0]) * math.sin(e))
