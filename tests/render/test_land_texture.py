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
