"""Trees as 3D geometry (render.vegetation): seeded, inside the rich land's woods and on its
hedges, standing on the drawn relief, below the geometric horizon from every frame (checked
against the horizon's dip, scenes.horizon, and the module's closed-form bound), moved by one affine
matrix onto the curved earth under each camera; and, rendered, they are ground in both renderers'
masks and nearer than the flat ground behind them."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from horizon_bench.render.base import Pose
from horizon_bench.render.ground_mesh import relief_mesh, relief_surface_m
from horizon_bench.render.land_texture import hedge_cover, woods_cover
from horizon_bench.render.vegetation import (
    SINK_M,
    TREE_HEIGHT_M,
    below_horizon_rad,
    curvature_matrix,
    flight_path_m,
    horizon_reach_m,
    merged_mesh,
    plant_trees,
    prototype,
)
from horizon_bench.scenes.attitude import Mount, world_from_body
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.spec import SpecError, parse_spec

from tests.render.closeup import (
    cache_small_tiles,
    closeup_view,
    pixel_rays,
    render_depth_and_sky,
    rich_land_spec,
    small_tiles,
)


def _spec(earth: str = "spherical", altitude: float = 120.0, relief: float = 30.0, width: int = 48, **flight):
    return rich_land_spec("trees", "hills", relief, {"trees": True}, {"altitude_m": altitude, **flight}, earth=earth,
                          width=width)  # fmt: skip


@pytest.fixture(scope="module")
def planted():
    spec = _spec()
    tiles = small_tiles(spec)
    return spec, tiles, plant_trees(spec, tiles)


def _unstored(spec, trees) -> np.ndarray:
    """Flat-earth base heights: the stored ones without the drop seen from the origin."""
    return trees.xyz[:, 2] + spec.world.model().drop_m(np.hypot(*trees.xyz[:, :2].T))


def test_the_same_seed_plants_the_same_trees_and_another_seed_others(planted):
    spec, tiles, trees = planted
    assert len(trees) > 500
    again = plant_trees(spec, tiles)
    for f in fields(trees):
        assert np.array_equal(getattr(trees, f.name), getattr(again, f.name)), f.name
    other_spec = spec.model_copy(update={"seed": 6})
    other = plant_trees(other_spec, small_tiles(other_spec))
    shared = {tuple(p) for p in np.round(trees.xyz[:, :2], 3)} & {tuple(p) for p in np.round(other.xyz[:, :2], 3)}
    assert not shared


def test_trees_stand_in_the_woods_or_on_the_hedges_of_the_tiles(planted):
    _, tiles, trees = planted
    x, y = trees.xyz[:, 0], trees.xyz[:, 1]
    woods, hedges = woods_cover(tiles, x, y), hedge_cover(tiles, x, y)
    assert np.all((woods > 0.0) | (hedges > 0.5))
    # Most stand where the woods are dense; in open fields (neither) there is none.
    assert np.mean(woods > 0.5) > 0.5
    gen = np.random.default_rng(1)
    px, py = gen.uniform(x.min(), x.max(), (2, 20000))
    open_land = (woods_cover(tiles, px, py) == 0.0) & (hedge_cover(tiles, px, py) < 0.05)
    assert open_land.mean() > 0.2  # the land has open fields to leave empty
    lo, hi = TREE_HEIGHT_M
    assert trees.height_m.min() >= lo and trees.height_m.max() <= hi
    lum = trees.albedo @ np.array([0.2126, 0.7152, 0.0722])
    assert lum.min() >= 0.03 - 1e-6 and lum.max() <= 0.07 + 1e-6


def test_trees_stand_on_the_relief_as_drawn(planted):
    """Each base lies SINK_M under the relief mesh's surface: at mesh vertices that surface is the
    height field (the mesh's own vertices), between them the plane of the triangle."""
    spec, _, trees = planted
    ground = relief_surface_m(spec, trees.xyz[:, 0], trees.xyz[:, 1])
    assert np.allclose(_unstored(spec, trees), ground - SINK_M, atol=1e-6)
    verts, tris = relief_mesh(spec)
    some = verts[tris[200_000:200_050]]  # triangles a few hundred metres out
    centroid = some.mean(1)
    assert np.allclose(relief_surface_m(spec, centroid[:, 0], centroid[:, 1]), centroid[:, 2], atol=1e-6)
    assert ground.max() > 10.0  # on hills, not on the datum


@pytest.mark.parametrize("altitude", [35.0, 120.0])
def test_no_tree_top_reaches_the_horizon_from_any_frame(altitude):
    spec = _spec(altitude=altitude, relief=0.0, width=64)
    trees = plant_trees(spec, small_tiles(spec))
    earth = spec.world.model()
    top = np.c_[trees.xyz[:, :2], _unstored(spec, trees) + trees.height_m]
    for cam in flight_path_m(spec, points=spec.frames):
        # Against the dip itself, computed independently: the top's depression below the horizontal.
        d = np.hypot(*(top[:, :2] - cam[:2]).T)
        depression = np.arctan2(cam[2] - (top[:, 2] - earth.drop_m(d)), d)
        assert np.all(depression > earth.dip_rad(float(cam[2])))
        assert np.all(below_horizon_rad(cam, top, earth) > 0)
    # Flying low, the bound binds: no 25 m tree beyond the closed-form reach of the lowest frame.
    reach = horizon_reach_m(altitude, TREE_HEIGHT_M[1], earth)
    near = np.min([np.hypot(*(top[:, :2] - c[:2]).T) for c in flight_path_m(spec)], 0)
    tall = trees.height_m > 24.0
    if altitude < 50.0:
        assert reach < 3500.0 and near[tall].max() < reach * 1.02
    assert len(trees) > 100


def test_the_closed_form_reach_is_where_a_tree_top_meets_the_horizon():
    earth = Earth("spherical", 6_371_000.0, 0.0)
    h, tall = 100.0, 25.0
    d = horizon_reach_m(h, tall, earth)
    assert d == pytest.approx(17_800, rel=0.01)
    for dist, below in ((0.97 * d, True), (1.03 * d, False)):
        margin = below_horizon_rad(np.array([0.0, 0.0, h]), np.array([[dist, 0.0, tall]]), earth)[0]
        assert (margin > 0) == below, (dist, margin)
    assert horizon_reach_m(h, tall, Earth("flat", 6_371_000.0, 0.0)) == math.inf


def test_one_matrix_moves_every_tree_onto_the_earth_under_the_camera():
    earth = Earth("spherical", 6_371_000.0, 0.1)
    gen = np.random.default_rng(2)
    p = np.c_[gen.uniform(-8000, 8000, (500, 2)), gen.uniform(0, 30, 500)]
    camera = np.array([2500.0, -1800.0])
    stored = p - np.c_[np.zeros((500, 2)), earth.drop_m(np.hypot(*p[:, :2].T))]
    moved = stored @ curvature_matrix(earth, camera)[:3, :3].T + curvature_matrix(earth, camera)[:3, 3]
    want = p[:, 2] - earth.drop_m(np.hypot(*(p[:, :2] - camera).T))
    assert np.abs(moved[:, 2] - want).max() < 1e-4 and np.array_equal(moved[:, :2], p[:, :2])


def test_the_merged_mesh_is_the_prototypes_placed(planted):
    trees = planted[2]
    verts, faces, albedo = merged_mesh(trees)
    per = [len(prototype(k)[0]) for k in (0, 1)]
    counts = np.bincount(trees.kind, minlength=2)
    assert len(verts) == counts @ per == len(albedo) and faces.max() == len(verts) - 1
    first = trees.take(np.flatnonzero(trees.kind == 0)[:1])
    v = verts[: per[0]]
    assert v[:, 2].max() == pytest.approx(first.xyz[0, 2] + first.height_m[0], abs=1e-3)
    radius = np.hypot(*(v[:, :2] - first.xyz[0, :2]).T).max()
    assert radius == pytest.approx(first.crown_m[0], rel=1e-3)
    for kind in (0, 1):  # closed crowns wound outwards: the signed volume is positive
        pv, pf = prototype(kind)
        tri = pv[pf[: len(pf) - 8]]
        assert np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() > 0


def test_trees_need_the_rich_land():
    with pytest.raises(SpecError, match="trees"):
        parse_spec({"name": "x", "terrain": {"trees": True, "ground_detail": "plain"}})
    assert parse_spec({"name": "x"}).terrain.trees is False


# -- rendered: a close-up, 96x72, one sample ------------------------------------------------------
def _closeup(root):
    """A spec flown at 40 m over small woods, looking 8 deg down, with its small tiles cached where
    the renderers read them (so the test does not build full-size tiles)."""
    spec = parse_spec({
        "name": "x", "seed": 3, "frames": 1, "world": {"earth": "flat"},
        "terrain": {"kind": "hills", "relief_height_m": 0.0, "field_size_m": 40.0, "ground_detail": "rich",
                    "trees": True},
        "flight": {"altitude_m": 40.0, "trim_pitch_deg": -8.0},
        "rig": {"cameras": [{"name": "c", "hfov_deg": 40, "width": 96, "height": 72}]},
    })  # fmt: skip
    cache_small_tiles(root, spec)
    over = closeup_view()
    pose = Pose(0, "c", np.array([0.0, 0.0, -40.0]), world_from_body(0.0, math.radians(-8.0), 0.0), Mount(0, 0, 0))
    return spec, over, pose


def _tree_pixels(over, pose, depth, sky):
    """Pixels nearer than the flat ground along their ray (by a fifth: a tree in front of it)."""
    rays, down = pixel_rays(over, pose)
    length = np.linalg.norm(rays, axis=-1)
    down = down / length
    ground = down > 0
    flat = np.where(ground, 40.0 / np.where(ground, down, 1.0), np.inf)
    # Depth along the optical axis or along the ray: both below 0.8 of the ground's distance.
    return ground & ~sky & (depth < 0.8 * flat / np.maximum(length, 1.0)), ground


@pytest.mark.slow  # 5-12 s each on 2 busy cores: the scene build (planting, tiles) dominates
@pytest.mark.parametrize("renderer", ["mitsuba", "blender"])
def test_rendered_trees_are_ground_in_the_mask_in_front_of_the_ground(tmp_path, renderer):
    spec, over, pose = _closeup(tmp_path)
    depth, sky_mask = render_depth_and_sky(renderer, spec, over, pose, tmp_path)
    trees, ground = _tree_pixels(over, pose, depth, sky_mask)
    assert trees.sum() > 0.2 * ground.sum()
    assert not sky_mask[ground].any()  # every ray below the horizon hits the ground or a tree
