"""The rich land in Mitsuba (render.mitsuba.land) is render.land_texture's formula on its tiles:
the texture evaluated at world positions equals the numpy composition there."""

from __future__ import annotations

import numpy as np
import pytest
from horizon_bench.render.land_texture import compose, land_tiles
from horizon_bench.scenes.spec import TerrainSpec

pytest.importorskip("mitsuba")


def test_mitsuba_land_texture_is_the_numpy_composition():
    import drjit as dr
    import mitsuba as mi
    from horizon_bench.render.mitsuba import choose_variant
    from horizon_bench.render.mitsuba.land import land_texture

    choose_variant(quiet=True)
    tiles = land_tiles(TerrainSpec(kind="hills", field_size_m=20.0), 3, field_texels=64, detail_texels=32,
                       woods_texels=48)  # fmt: skip
    texture = land_texture(mi, tiles)
    x, y = np.random.default_rng(0).uniform(-3000.0, 3000.0, (2, 1000))
    si = dr.zeros(mi.SurfaceInteraction3f, len(x))
    # The scene's uv unit is the fields' period, counted from the world's origin (render.mitsuba.scene).
    si.uv = mi.Point2f((x / tiles.fields_m).astype(np.float32), (y / tiles.fields_m).astype(np.float32))
    got = np.array(texture.eval(si)).T
    want = compose(tiles, x, y)
    assert np.abs(got - want).max() < 1e-4 * want.max()
    # Rows run north: the same positions mirrored north-south give another albedo.
    assert np.abs(compose(tiles, x, -y) - want).mean() > 0.1 * want.mean()
