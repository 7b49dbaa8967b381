"""The surfaces every renderer shares: the sea's wave normals (render.wave_texture) and the urban
edge's buildings (render.buildings, render.ground_mesh)."""

import math

import numpy as np
from horizon_bench.render.buildings import buildings_drop_m
from horizon_bench.render.ground_mesh import buildings_centre, buildings_mesh, quads_to_triangles
from horizon_bench.render.water import wave_bump_strength, wave_frequency_per_m
from horizon_bench.render.wave_texture import wave_normals, wave_tile_m
from horizon_bench.scenes.spec import load_spec, with_overrides


def _decode(tile):
    return 2.0 * tile.astype(np.float64) - 1.0


def test_wave_normals_are_unit_upward_and_seamless():
    tile_m = wave_tile_m(4, 14400.0)
    assert math.isclose(14400.0 / tile_m, round(14400.0 / tile_m))  # repeats in step with the field tile
    n = _decode(wave_normals(4, 11, tile_m, texels=256))
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-5)
    assert n[..., 2].min() > 0.9
    # Seamless: the step from the last column (row) to the first is no larger than steps inside.
    inner = np.abs(np.diff(n, axis=1)).max()
    assert np.abs(n[:, 0] - n[:, -1]).max() <= 1.5 * inner
    assert np.abs(n[0] - n[-1]).max() <= 1.5 * np.abs(np.diff(n, axis=0)).max()
    # The same seed gives the same waves; another seed others.
    np.testing.assert_array_equal(wave_normals(4, 11, tile_m, texels=64), wave_normals(4, 11, tile_m, texels=64))
    assert not np.array_equal(wave_normals(4, 11, tile_m, texels=64), wave_normals(4, 12, tile_m, texels=64))


def test_wave_tilt_follows_the_bump_strength():
    # A flat surface (strength 0) would be untilted; the mixed normal is tilted less than the
    # full bump's normal by about the strength, as Blender's Bump node mixes them.
    tile_m = wave_tile_m(4)
    n = _decode(wave_normals(4, 3, tile_m, texels=256))
    tilt = np.arccos(np.clip(n[..., 2], -1, 1))
    assert 0.0 < tilt.mean() < math.radians(10.0)
    calmer = _decode(wave_normals(1, 3, wave_tile_m(1), texels=256))
    assert np.arccos(calmer[..., 2]).mean() < tilt.mean()
    assert wave_bump_strength(1) < wave_bump_strength(4) and wave_frequency_per_m(4) < wave_frequency_per_m(1)


def test_buildings_drop_with_the_curvature_at_their_centre():
    spec = with_overrides(load_spec("urban-edge"), frames=1)
    earth = spec.world.model()
    centre = np.array(buildings_centre(spec))
    assert buildings_drop_m(spec, earth, centre) == 0.0
    away = centre + np.array([3000.0, 4000.0])
    assert math.isclose(buildings_drop_m(spec, earth, away), float(earth.drop_m(5000.0)))
    verts, quads = buildings_mesh(spec)
    tris = quads_to_triangles(quads)
    assert tris.shape == (2 * len(quads), 3) and tris.max() < len(verts)
    # Each quad's two triangles cover it: their areas sum to the quad's.
    a, b, c, d = (verts[quads[:, i]] for i in range(4))
    quad_area = 0.5 * np.linalg.norm(np.cross(c - a, d - b), axis=-1)
    t = verts[tris]
    tri_area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=-1)
    np.testing.assert_allclose(tri_area[: len(quads)] + tri_area[len(quads) :], quad_area, rtol=1e-6)


def test_building_faces_point_out_of_their_box():
    """One-sided BSDFs (Mitsuba's) are black from behind, and flat shading takes each face's own
    normal: every triangle's normal, by its winding, must point away from its box's centre."""
    verts, quads = buildings_mesh(with_overrides(load_spec("urban-edge"), frames=1))
    tris = quads_to_triangles(quads).astype(int)
    t = verts[tris]
    normal = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    box_centre = verts.reshape(-1, 8, 3).mean(axis=1)[tris[:, 0] // 8]
    outward = np.einsum("ij,ij->i", normal, t.mean(axis=1) - box_centre)
    assert (outward > 0).all()
    roofs = normal[:, 2] > 0.5 * np.linalg.norm(normal, axis=1)
    assert roofs.sum() == 2 * len(quads) // 5  # two triangles per roof, one roof in five faces, all up
