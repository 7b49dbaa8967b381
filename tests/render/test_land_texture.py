"""The rich land's tiles (render.land_texture): seeded, seamless, within the stated albedos, and
the plain look's tile unchanged."""

from __future__ import annotations

import hashlib
from fractions import Fraction

import numpy as np
import pytest
from horizon_bench.core.images import LUMA
from horizon_bench.render.field_texture import field_albedo
from horizon_bench.render.land_texture import (
    FIELD_LUMINANCE,
    SNOW_LUMINANCE,
    WOODS_LUMINANCE,
    WOODS_RGB,
    compose,
    land_tiles,
    periods_m,
)
from horizon_bench.scenes.spec import SpecError, TerrainSpec, parse_spec

# Small tiles of small fields: every feature at a few texels, fast to make.
SMALL = {"field_texels": 256, "detail_texels": 512, "woods_texels": 96}
HILLS = TerrainSpec(kind="hills", field_size_m=20.0)


@pytest.fixture(scope="module")
def tiles():
    return land_tiles(HILLS, 11, **SMALL)


def test_the_tiles_are_the_same_for_a_seed_and_differ_across_seeds(tiles):
    again = land_tiles(HILLS, 11, **SMALL)
    other = land_tiles(HILLS, 12, **SMALL)
    for name in ("fields", "detail", "woods"):
        assert np.array_equal(getattr(tiles, name), getattr(again, name)), name
        # Different seeds: unrelated patterns, not one pattern again.
        r = np.corrcoef(getattr(tiles, name).ravel(), getattr(other, name).ravel())[0, 1]
        assert abs(r) < 0.3, (name, r)


@pytest.mark.parametrize("name", ["fields", "detail", "woods"])
def test_every_tile_is_seamless_across_its_wrap(tiles, name):
    """A periodic tile steps across its edge (last row to first) as little as between neighbours
    inside, and far less than between rows a third of the tile apart (what a cut would show)."""
    t = getattr(tiles, name)
    for axis in (0, 1):
        rows = np.moveaxis(t, axis, 0)
        inner = np.abs(np.diff(rows, axis=0)).mean()
        seam = np.abs(rows[0] - rows[-1]).mean()
        apart = np.abs(rows - np.roll(rows, len(rows) // 3, 0)).mean()
        assert seam < 1.6 * inner < apart, (axis, seam, inner, apart)


def test_periods_detail_divides_the_fields_and_woods_never_repeat_with_them():
    p, d, v = periods_m(TerrainSpec(field_size_m=120.0))
    assert p == 64 * 120.0 and abs(p / d - round(p / d)) < 1e-9 and 80.0 < d < 120.0
    # No common period within 20 fields' tiles: V / P is no fraction of small terms.
    closest = Fraction(v / p).limit_denominator(20)
    assert abs(v / p - float(closest)) > 1e-3


def test_the_albedo_is_that_of_vegetation_and_soil(tiles):
    """Luminance of fields in FIELD_LUMINANCE and of woods in WOODS_LUMINANCE, also after the
    detail tile's grain; every land cover class is present and woods cover a share of the land."""
    gen = np.random.default_rng(0)
    x, y = gen.uniform(-5e3, 5e3, (2, 20000))
    lum = compose(tiles, x, y) @ LUMA
    lowest = min(WOODS_LUMINANCE[0], FIELD_LUMINANCE[0])
    assert lum.min() >= lowest - 1e-6 and lum.max() <= FIELD_LUMINANCE[1] + 1e-6
    field_lum = tiles.fields @ LUMA
    assert field_lum.min() >= FIELD_LUMINANCE[0] and field_lum.max() <= FIELD_LUMINANCE[1]
    assert np.percentile(field_lum, 95) > 0.105 and np.percentile(field_lum, 5) < 0.056  # stubble and crops
    assert 0.15 < tiles.woods.mean() < 0.35  # hills: a quarter of the land under woods
    trees = WOODS_RGB @ LUMA * tiles.detail[..., 1]
    assert trees.min() >= WOODS_LUMINANCE[0] and trees.max() <= WOODS_LUMINANCE[1]


def test_plain_keeps_todays_tile_byte_for_byte():
    terrain = TerrainSpec(field_size_m=120.0, ground_detail="plain")
    # The SHA-256 of the committed field_albedo's tile (before ground_detail existed).
    digest = hashlib.sha256(field_albedo(terrain, 2020, texels=64).tobytes()).hexdigest()
    assert digest == PLAIN_TILE_SHA256


def test_ground_detail_is_checked_by_name():
    with pytest.raises(SpecError, match="ground_detail"):
        parse_spec({"name": "x", "terrain": {"ground_detail": "lush"}})


PLAIN_TILE_SHA256 = "d91322b64e6f605d73184974dc56912a66214863c9c096d03941f8ddb825f4bf"


# The SHA-256 of the summer tiles (fields, detail, woods, hedges) of HILLS and seed 11 at SMALL texels,
# as the module made them before the land cover could be chosen.
SUMMER_TILES_SHA256 = "6b2d2438285a9f8eaf291164b90544c4a576a09bd4f902b79cec81230ce7ace6"


def _tiles_digest(t) -> str:
    return hashlib.sha256(
        b"".join(getattr(t, n).tobytes() for n in ("fields", "detail", "woods", "hedges"))
    ).hexdigest()


def test_summer_keeps_todays_tiles_byte_for_byte(tiles):
    assert _tiles_digest(tiles) == SUMMER_TILES_SHA256


@pytest.fixture(scope="module")
def snow():
    return land_tiles(TerrainSpec(kind="hills", field_size_m=20.0, land_cover="snow"), 11, **SMALL)


def test_snow_is_white_fields_with_dark_lines_under_the_same_woods(tiles, snow):
    """Snow's fields lie in SNOW_LUMINANCE, most of them as bright as fresh or packed snow; hedges,
    fences and roads stay dark (a few per cent of the texels), under half the summer's woods."""
    field_lum = snow.fields @ LUMA
    assert field_lum.max() <= SNOW_LUMINANCE[1] + 1e-6
    assert np.median(field_lum) > 0.45 > 6 * np.median(tiles.fields @ LUMA)
    dark = np.mean(field_lum < 0.2)
    assert 0.01 < dark < 0.2, dark  # the field edges' lines, not a dark land
    # The layout is the summer's (same seed, same fields): the hedgerows are where they were, and the
    # woods, half of the summer's, lie inside the summer's woods.
    assert np.array_equal(snow.hedges, tiles.hedges) and np.all(snow.woods <= tiles.woods)
    assert 0.4 < snow.woods.mean() / tiles.woods.mean() < 0.6
    assert np.all(field_lum[tiles.hedges > 0.99] < 0.05)  # a hedgerow is dark on snow too
    # Snow's grain is weaker than crops': the detail tile's field channel spreads less.
    assert np.ptp(snow.detail[..., 0]) < 0.5 * np.ptp(tiles.detail[..., 0])
    assert np.array_equal(snow.detail[..., 1], tiles.detail[..., 1])  # the crowns are the same trees


def test_land_cover_needs_the_rich_land_and_is_left_out_of_the_resolved_spec_by_default():
    with pytest.raises(SpecError, match="land_cover"):
        parse_spec({"name": "x", "terrain": {"land_cover": "snow", "ground_detail": "plain"}})
    with pytest.raises(SpecError, match="land_cover"):
        parse_spec({"name": "x", "terrain": {"land_cover": "ice"}})
    # A spec written before land_cover existed resolves as it did: the same sequence, the same tiles' cache.
    assert "land_cover" not in parse_spec({"name": "x"}).resolved()["terrain"]
    snowy = parse_spec({"name": "x", "terrain": {"land_cover": "snow"}})
    assert snowy.resolved()["terrain"]["land_cover"] == "snow"
    assert parse_spec(snowy.resolved()).terrain.land_cover == "snow"
