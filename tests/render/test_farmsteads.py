"""Farm buildings as 3D geometry (render.farmsteads): seeded, off woods and roads, villages along
the roads, closed outward-facing meshes, below the geometric horizon from every frame (checked on
the sphere itself), and, rendered, ground in both renderers' masks and nearer than the ground."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from horizon_bench.render.base import Pose
from horizon_bench.render.farmsteads import (
    HOUSE_SIZE_M,
    SETBACK_M,
    WOODS_LIMIT,
    merged_mesh,
    place_buildings,
    road_cover,
)
from horizon_bench.render.land_texture import PALETTES, LandTiles, woods_cover
from horizon_bench.render.vegetation import flight_path_m
from horizon_bench.scenes.attitude import Mount, world_from_body
from horizon_bench.scenes.spec import SpecError, parse_spec

from tests.render.closeup import (
    cache_small_tiles,
    closeup_view,
    pixel_rays,
    render_depth_and_sky,
    rich_land_spec,
    small_tiles,
)


def _spec(earth: str = "spherical", altitude: float = 120.0, seed: int = 5, width: int = 320):
    return rich_land_spec("farms", "plains", 0.0, {"farmsteads": True}, {"altitude_m": altitude}, seed=seed,
                          earth=earth, width=width)  # fmt: skip


@pytest.fixture(scope="module")
def placed():
    spec = _spec()
    tiles = small_tiles(spec)
    return spec, tiles, place_buildings(spec, tiles)


def test_the_same_seed_places_the_same_buildings_and_another_seed_others(placed):
    spec, tiles, b = placed
    again = place_buildings(spec, tiles)
    assert len(b) > 50 and all(np.array_equal(getattr(b, f), getattr(again, f)) for f in b.__dataclass_fields__)
    other = place_buildings(_spec(seed=6), tiles)
    assert len(other) != len(b) or not np.array_equal(other.xyz, b.xyz)


def test_buildings_stand_off_the_woods_and_the_roads(placed):
    spec, tiles, b = placed
    assert np.all(woods_cover(tiles, b.xyz[:, 0], b.xyz[:, 1]) < WOODS_LIMIT)
    assert not road_cover(spec, tiles, b.xyz[:, 0], b.xyz[:, 1]).any()


def _road_tiles(tiles: LandTiles) -> tuple[LandTiles, float]:
    """The tiles with every field one colour and one east-west road 8 m wide at a known northing
    (on texels of 2.5 m)."""
    n = round(tiles.fields_m / 2.5)
    fields_rgb = np.broadcast_to(np.array([0.08, 0.1, 0.05], np.float32), (n, n, 3)).copy()
    y = (np.arange(n) + 0.5) / n * tiles.fields_m
    north = 0.3 * tiles.fields_m
    fields_rgb[np.abs(y - north) < 4.0] = PALETTES["summer"].road_rgb
    return replace(tiles, fields=fields_rgb, woods=np.zeros_like(tiles.woods)), north


def test_village_houses_line_the_road_with_their_ridges_along_it(placed):
    _, tiles, _ = placed
    roads, north = _road_tiles(tiles)
    b = place_buildings(_spec(width=640), roads)
    # Off the one road no farmstead's building shares a row: villages' houses are those within the
    # setback of the road's centre line (any period), each ridge east-west.
    offset = np.abs((b.xyz[:, 1] - north + roads.fields_m / 2) % roads.fields_m - roads.fields_m / 2)
    village = (offset >= SETBACK_M[0] - 1e-6) & (offset <= SETBACK_M[1] + 1e-6) & (b.size_m[:, 0] <= HOUSE_SIZE_M[0][1])
    ridge_east = np.abs(np.sin(b.yaw_rad[village])) < 1e-6
    assert village.sum() >= 8 and ridge_east.mean() > 0.9
    assert (offset < 3.5).sum() == 0  # nothing stands on the carriageway


def test_each_building_is_closed_but_for_its_floor_and_faces_outwards(placed):
    _, _, b = placed
    one = b.take(np.arange(3))
    verts, faces, albedo = merged_mesh(one)
    assert len(verts) == len(albedo) and faces.max() < len(verts)
    for k in range(3):
        v1, f1, _ = merged_mesh(one.take([k]))
        tri = v1[f1].astype(np.float64)
        # Seen from inside the (convex) building every face turns away: its normal points from the centre.
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        centre = np.r_[one.xyz[k, :2], one.xyz[k, 2] + 0.5 * one.size_m[k, 2]]
        assert np.all(np.einsum("ij,ij->i", normal, tri.mean(1) - centre) > 0)
    # Walls and roof in their own colours; coincident corners welded, every edge but the floor's is shared
    # by two faces running it in opposite directions.
    key = {tuple(np.round(v, 3)) for v in verts}
    assert len(key) == 3 * 10
    lookup = {tuple(np.round(v, 3)): i for i, v in enumerate(verts)}
    welded = np.vectorize(lambda i: lookup[tuple(np.round(verts[i], 3))])(faces)
    edges = {}
    for t in welded:
        for a, c in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            edges[(a, c)] = edges.get((a, c), 0) + 1
    open_edges = [e for e in edges if (e[1], e[0]) not in edges]
    assert len(open_edges) == 3 * 4 and all(edges[e] == 1 for e in edges)


@pytest.mark.parametrize("altitude", [30.0, 150.0])
def test_no_ridge_reaches_the_horizon_on_the_sphere(altitude):
    spec = _spec(altitude=altitude, width=640)
    b = place_buildings(spec, small_tiles(spec))
    earth = spec.world.model()
    r = earth.effective_radius_m
    flat_z = b.xyz[:, 2] + earth.drop_m(np.hypot(*b.xyz[:, :2].T))  # undo the drop stored from the origin
    ridge = flat_z + 0.3 + b.height_m()
    for cam in flight_path_m(spec, points=spec.frames):
        # Exactly on the sphere: the ridge at arc length d and height z, seen from height h above it.
        theta = np.hypot(*(b.xyz[:, :2] - cam[:2]).T) / r
        dx = (r + ridge) * np.sin(theta)
        dz = (r + ridge) * np.cos(theta) - (r + cam[2])
        dip = math.acos(r / (r + cam[2]))
        assert np.all(np.arctan2(-dz, dx) > dip)
    assert len(b) > 20


def test_farmsteads_need_the_rich_land():
    with pytest.raises(SpecError, match=r"farmsteads = true needs ground_detail = \"rich\""):
        parse_spec({"terrain": {"ground_detail": "plain", "farmsteads": True},
                    "rig": {"cameras": [{"name": "c", "hfov_deg": 40.0}]}})  # fmt: skip
    plain = parse_spec({"rig": {"cameras": [{"name": "c", "hfov_deg": 40.0}]}})
    assert "farmsteads" not in plain.resolved()["terrain"]  # off: the resolved form specs had before it


def _closeup(root):
    """A flat-earth spec, its small tiles cached where the renderers read them, and a pose 70 m from
    the nearest building, 12 m up, looking at it."""
    spec = parse_spec({**_spec(earth="flat", altitude=40.0, width=96).resolved(), "frames": 1})
    b = place_buildings(spec, cache_small_tiles(root, spec))
    k = int(np.argmax(b.size_m[:, 0] * b.size_m[:, 1]))
    target = b.xyz[k, :2]
    eye = target - np.array([0.0, 70.0])  # to its south, looking north
    over = closeup_view()
    r_wb = world_from_body(0.0, math.radians(-6.0), 0.0)
    pose = Pose(0, "c", np.array([eye[1], eye[0], -12.0]), r_wb, Mount(0, 0, 0))
    return spec, over, pose


@pytest.mark.slow  # a few seconds each: the scene build dominates
@pytest.mark.parametrize("renderer", ["mitsuba", "blender"])
def test_rendered_buildings_are_ground_in_the_mask_in_front_of_the_ground(tmp_path, renderer):
    spec, over, pose = _closeup(tmp_path)
    depth, sky_mask = render_depth_and_sky(renderer, spec, over, pose, tmp_path)
    _, down = pixel_rays(over, pose)
    ground = down > 0
    flat_z = np.where(ground, 12.0 / np.where(ground, down, 1.0), np.inf)  # the flat ground's depth on the axis
    nearer = ground & ~sky_mask & (depth < 0.8 * flat_z)
    assert nearer[20:60, 30:66].mean() > 0.1  # the building fills part of the view's middle
    assert not sky_mask[ground].any()
