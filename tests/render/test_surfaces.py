"""The surfaces every renderer shares: the urban edge's buildings (render.buildings,
render.ground_mesh); the sea's wave tile is tested in test_wave_texture.py."""

import math

import numpy as np
from horizon_bench.render.buildings import buildings_drop_m
from horizon_bench.render.ground_mesh import buildings_centre, buildings_mesh, quads_to_triangles
from horizon_bench.scenes.spec import load_spec, with_overrides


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
