"""The sea's tile (render.wave_texture): its slopes carry the Pierson-Moskowitz spectrum's slope
variance, its whitecaps Monahan's coverage, and together they give a camera edges to see."""

import math

import cv2
import numpy as np
from horizon_bench.render.water import (
    FOAM_ALBEDO,
    WATER_COLOR,
    mean_square_slope,
    peak_wavenumber,
    water_roughness,
    whitecap_coverage,
)
from horizon_bench.render.wave_texture import RESOLVED_BAND, foam_sharp_distance_m, sea_tile, spectrum, wave_tile_m
from horizon_bench.scenes.spec import load_spec, with_overrides


def test_slopes_carry_the_spectrum_slope_variance():
    tile_m = wave_tile_m(4, 14400.0)
    assert math.isclose(14400.0 / tile_m, round(14400.0 / tile_m))  # in step with the field tile
    tile = sea_tile(4, 11, tile_m, texels=256)
    # Independent reference: the integral of k^2 F(k) over the resolved band (the spreading integrates to 1).
    k = np.geomspace(2.0 * math.pi / tile_m, RESOLVED_BAND * peak_wavenumber(4), 20000)
    f = k**2 * spectrum(k, 4)
    expected = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(k)))
    assert 0.8 * expected < tile.resolved_mss < 1.2 * expected
    assert tile.resolved_mss < mean_square_slope(4)  # the rest stays microfacets
    assert water_roughness(4, tile.resolved_mss) < water_roughness(4)
    n = 2.0 * tile.normals().astype(np.float64) - 1.0
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-5)
    np.testing.assert_allclose(n[..., 0] / n[..., 2], -tile.slopes[..., 0], atol=1e-5)
    # Seamless: the step from the last column (row) to the first is no larger than steps inside.
    s = tile.slopes
    assert np.abs(s[:, 0] - s[:, -1]).max() <= 1.5 * np.abs(np.diff(s, axis=1)).max()
    assert np.abs(s[0] - s[-1]).max() <= 1.5 * np.abs(np.diff(s, axis=0)).max()
    np.testing.assert_array_equal(sea_tile(4, 11, tile_m, 64).slopes, sea_tile(4, 11, tile_m, 64).slopes)
    assert not np.array_equal(sea_tile(4, 11, tile_m, 64).slopes, sea_tile(4, 12, tile_m, 64).slopes)


def test_whitecaps_cover_monahans_share_on_the_crests_and_give_edges():
    assert whitecap_coverage(0) == 0.0 and 0.008 < whitecap_coverage(4) < 0.012 < whitecap_coverage(5)
    rough, calm = sea_tile(4, 3, wave_tile_m(4), texels=256), sea_tile(0, 3, wave_tile_m(0), texels=256)
    assert 0.75 * whitecap_coverage(4) < rough.foam.mean() < 1.25 * whitecap_coverage(4)
    assert calm.foam.max() == 0.0

    def edges(tile):  # the albedo a camera looking straight down would see, through Canny
        albedo = np.mean(WATER_COLOR) + tile.foam * (np.mean(FOAM_ALBEDO) - np.mean(WATER_COLOR))
        img = np.clip(255.0 * albedo / np.mean(FOAM_ALBEDO), 0, 255).astype(np.uint8)
        return (cv2.Canny(cv2.GaussianBlur(img, (0, 0), 1.0), 50, 150) > 0).mean()

    assert edges(calm) == 0.0 and 0.005 < edges(rough) < 0.2


def test_foam_is_sharp_while_a_whitecap_spans_a_pixel():
    spec = with_overrides(load_spec("sea"), frames=1, resolution=(640, 480))
    pixel_rad = 1.0 / max(c.camera().fx for c in spec.rig.cameras)
    d = foam_sharp_distance_m(spec)
    # At that distance a 4 m whitecap seen at the depression altitude / d spans one pixel along the range.
    assert math.isclose(4.0 * spec.flight.altitude_m / d / d, pixel_rad, rel_tol=1e-9)
    half = with_overrides(load_spec("sea"), frames=1, resolution=(320, 240))
    assert foam_sharp_distance_m(half) < d
