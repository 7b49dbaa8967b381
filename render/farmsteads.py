"""Farm buildings as 3D geometry on the rich farmland (``TerrainSpec.farmsteads``): scattered
farmsteads and small villages along the roads, in numpy, one definition for both renderers
(Blender and Mitsuba draw :func:`merged_mesh`; ``render.blender.farmsteads``,
``render.mitsuba.scene``).

- Farmsteads: a Poisson scatter, one per ``FARMSTEAD_SPACING_M``^2 on average, each a house and
  two to five barns and sheds around a yard, sharing one orientation, off woods and roads.
- Villages: one per ``VILLAGE_SPACING_M``^2 on average, centred on a road of the land's tiles (a
  texel of the road's colour, :data:`render.land_texture.PALETTES`), its houses in a row on both
  sides of the road, along the road's direction there (the principal axis of the road's texels
  within ``ROAD_PROBE_M``), their ridges parallel to it, set back from the carriageway.
- Each building is a box under a gable roof (walls and roof their own albedo), its foot
  ``vegetation.SINK_M`` below the lowest corner's ground, so none floats on the relief mesh.

Like the trees (``render.vegetation``, whose flight path, curvature drop and horizon test are
reused) they stand only within reach of the flight, where a building's longest side spans
``MIN_SIZE_PX`` pixels of the rig's longest focal length from the nearest frame, at most
``MAX_BUILDINGS`` of them (the largest in the picture first), and only where the ridge stays
``vegetation.HORIZON_MARGIN_RAD`` below the geometric horizon from every frame: the closed-form
bound (:func:`render.vegetation.horizon_reach_m`) puts a 14 m ridge seen from 100 m at 17.8 km
or more, beyond the reach, so the test drops a building only at low altitude.
Axes: x east, y north, z up (the renderers' world); vertices stored with the curvature drop seen
from the origin, moved per frame by ``vegetation.curvature_matrix``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render.ground_mesh import relief_surface_m
from horizon_bench.render.land_texture import PALETTES, LandTiles, woods_cover
from horizon_bench.render.vegetation import SINK_M, flight_path_m, longest_focal_px, select_in_reach
from horizon_bench.scenes.spec import SequenceSpec

FARMSTEAD_SPACING_M = 800.0  # one farmstead per 0.64 km^2: European arable land
VILLAGE_SPACING_M = 4000.0  # one village per 16 km^2
BARNS_PER_FARMSTEAD = (2, 5)
HOUSES_PER_VILLAGE = (8, 24)
YARD_M = 45.0  # a farmstead's buildings within this of its centre
HOUSE_SIZE_M = ((9.0, 14.0), (7.0, 10.0), (4.5, 6.5), (3.0, 5.0))  # length, width, walls, roof rise
BARN_SIZE_M = ((15.0, 45.0), (10.0, 22.0), (5.0, 8.0), (2.5, 5.0))
HOUSE_SPACING_M = (16.0, 30.0)  # plot to plot along a village street
SETBACK_M = (11.0, 18.0)  # a village house's centre from the road's centre line
ROAD_PROBE_M, ROAD_PROBE_STEP_M = 40.0, 2.0
ROAD_TOLERANCE = 0.05  # a texel within 5 % (relative RGB distance) of the road's colour is road
WOODS_LIMIT = 0.3  # no building where the woods' cover exceeds this
MIN_SIZE_PX = 3.0
MAX_BUILDINGS = 30_000
# Linear RGB albedos: rendered or whitewashed walls, brick, dark timber; clay tile, slate, metal.
WALL_RGB = np.array([[0.42, 0.40, 0.36], [0.22, 0.12, 0.08], [0.10, 0.08, 0.06]])
ROOF_RGB = np.array([[0.16, 0.06, 0.04], [0.06, 0.06, 0.07], [0.24, 0.25, 0.26]])
HOUSE_WALLS, HOUSE_ROOFS = (0.6, 0.4, 0.0), (0.6, 0.4, 0.0)  # shares of WALL_RGB / ROOF_RGB
BARN_WALLS, BARN_ROOFS = (0.1, 0.3, 0.6), (0.2, 0.3, 0.5)


@dataclass(frozen=True)
class Buildings:
    """Gable-roofed buildings (N of them): centre of the foot (x east, y north, z the foot, m),
    ridge direction (rad from east, counter-clockwise), length along the ridge, width, wall
    height and roof rise (m), and linear RGB albedos of the walls and the roof."""

    xyz: np.ndarray  # (N, 3) float64
    yaw_rad: np.ndarray  # (N,)
    size_m: np.ndarray  # (N, 4): length, width, walls, roof rise
    wall_rgb: np.ndarray  # (N, 3) float32
    roof_rgb: np.ndarray  # (N, 3) float32

    def __len__(self) -> int:
        return len(self.yaw_rad)

    def take(self, keep: np.ndarray) -> Buildings:
        """The buildings selected by ``keep`` (a boolean mask or indices)."""
        return Buildings(*(getattr(self, f)[keep] for f in self.__dataclass_fields__))

    def height_m(self) -> np.ndarray:
        """The ridge's height above the foot (m), the sink included."""
        return self.size_m[:, 2] + self.size_m[:, 3]


def road_cover(spec: SequenceSpec, tiles: LandTiles, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """Whether the fields' tile shows road at world positions (bool): the nearest texel's colour
    within ``ROAD_TOLERANCE`` of the land cover's road colour."""
    n = tiles.fields.shape[0]
    col = np.floor(np.mod(np.asarray(x_m) / tiles.fields_m, 1.0) * n).astype(int) % n
    row = np.floor(np.mod(np.asarray(y_m) / tiles.fields_m, 1.0) * n).astype(int) % n
    road = PALETTES[spec.terrain.land_cover].road_rgb
    dist = np.linalg.norm(tiles.fields[row, col] - road, axis=-1) / np.linalg.norm(road)
    return dist < ROAD_TOLERANCE


def _draw(gen: np.random.Generator, n: int, sizes: tuple, walls: tuple, roofs: tuple) -> tuple:
    size = np.stack([gen.uniform(*r, n) for r in sizes], -1)
    wall = WALL_RGB[gen.choice(len(WALL_RGB), n, p=walls)] * gen.uniform(0.85, 1.15, (n, 1))
    roof = ROOF_RGB[gen.choice(len(ROOF_RGB), n, p=roofs)] * gen.uniform(0.85, 1.15, (n, 1))
    return size, wall, roof


def _farmsteads(gen: np.random.Generator, lo: np.ndarray, hi: np.ndarray) -> tuple:
    area = float(np.prod(hi - lo))
    count = gen.poisson(area / FARMSTEAD_SPACING_M**2)
    centre = gen.uniform(lo, hi, (count, 2))
    yaw = gen.uniform(0.0, math.pi, count)
    barns = gen.integers(BARNS_PER_FARMSTEAD[0], BARNS_PER_FARMSTEAD[1] + 1, count)
    parts = []
    for c, a, k in zip(centre, yaw, barns, strict=True):
        offset = gen.uniform(-YARD_M, YARD_M, (k + 1, 2))
        offset[0] *= 0.3  # the house near the yard's middle
        turn = a + (math.pi / 2) * gen.integers(0, 2, k + 1)  # barns square to the house or along it
        h = _draw(gen, 1, HOUSE_SIZE_M, HOUSE_WALLS, HOUSE_ROOFS)
        b = _draw(gen, k, BARN_SIZE_M, BARN_WALLS, BARN_ROOFS)
        parts.append((c + offset, turn, *(np.concatenate([x, y]) for x, y in zip(h, b, strict=True))))
    return parts


def _villages(gen: np.random.Generator, spec: SequenceSpec, tiles: LandTiles, lo: np.ndarray,
              hi: np.ndarray) -> list:  # fmt: skip
    area = float(np.prod(hi - lo))
    wanted = gen.poisson(area / VILLAGE_SPACING_M**2)
    candidates = gen.uniform(lo, hi, (400 * max(wanted, 1), 2))
    centres = candidates[road_cover(spec, tiles, candidates[:, 0], candidates[:, 1])][:wanted]
    g = np.arange(-ROAD_PROBE_M, ROAD_PROBE_M + ROAD_PROBE_STEP_M / 2, ROAD_PROBE_STEP_M)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))
    disc = gx**2 + gy**2 <= ROAD_PROBE_M**2
    gx, gy = gx[disc], gy[disc]
    parts = []
    for c in centres:
        on = road_cover(spec, tiles, c[0] + gx, c[1] + gy)
        pts = np.stack([gx[on], gy[on]], -1)
        pts = pts - pts.mean(0)
        v = np.linalg.eigh(pts.T @ pts)[1]
        along = v[:, 1]  # the principal axis: the road's direction
        side = np.array([-along[1], along[0]])
        n = int(gen.integers(HOUSES_PER_VILLAGE[0], HOUSES_PER_VILLAGE[1] + 1))
        t = np.cumsum(gen.uniform(*HOUSE_SPACING_M, n))
        t -= t.mean()
        sign = np.where(gen.uniform(0.0, 1.0, n) < 0.5, -1.0, 1.0)
        xy = c + t[:, None] * along + (sign * gen.uniform(*SETBACK_M, n))[:, None] * side
        yaw = np.full(n, math.atan2(along[1], along[0]))
        size, wall, roof = _draw(gen, n, HOUSE_SIZE_M, HOUSE_WALLS, HOUSE_ROOFS)
        parts.append((xy, yaw, size, wall, roof))
    return parts


def place_buildings(spec: SequenceSpec, tiles: LandTiles) -> Buildings:
    """The farmsteads' and villages' buildings of ``spec`` on the rich land ``tiles``;
    deterministic in the spec's seed, foot z with the curvature drop seen from the origin."""
    path = flight_path_m(spec)
    earth = spec.world.model()
    focal = longest_focal_px(spec)
    gen = rng(spec.seed, "terrain", "farmsteads")
    reach = BARN_SIZE_M[0][1] * focal / MIN_SIZE_PX
    lo, hi = path[:, :2].min(0) - reach, path[:, :2].max(0) + reach
    parts = _farmsteads(gen, lo, hi) + _villages(gen, spec, tiles, lo, hi)
    if not parts:
        return _empty()
    xy, yaw, size, wall, roof = (np.concatenate(p) for p in zip(*parts, strict=True))
    # Off the woods and the roads: the foot's centre and its four corners.
    corners = _footprints(xy, yaw, size)
    pts = np.concatenate([xy[:, None], corners], 1)
    clear = ~road_cover(spec, tiles, pts[..., 0], pts[..., 1]).any(1)
    clear &= woods_cover(tiles, xy[:, 0], xy[:, 1]) < WOODS_LIMIT
    ground = relief_surface_m(spec, corners[..., 0], corners[..., 1]).min(1) - SINK_M
    found = Buildings(np.c_[xy, ground], yaw, size, wall.astype(np.float32), roof.astype(np.float32))
    # The longest side's pixels from the nearest frame, the ridge (the sink included) under the horizon.
    chosen, stored = select_in_reach(path, earth, found.xyz, ground, size[:, 0], SINK_M + found.height_m(), focal,
                                     min_px=MIN_SIZE_PX, most=MAX_BUILDINGS, eligible=clear)  # fmt: skip
    return replace(found.take(chosen), xyz=stored)


def _empty() -> Buildings:
    z = np.zeros((0, 3))
    return Buildings(z, np.zeros(0), np.zeros((0, 4)), z.astype(np.float32), z.astype(np.float32))


def _footprints(xy: np.ndarray, yaw: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The four corners (N, 4, 2) of each foot, counter-clockwise seen from above."""
    unit = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    local = unit[None] * size[:, None, :2]
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    return np.stack([c * local[..., 0] - s * local[..., 1], s * local[..., 0] + c * local[..., 1]], -1) + xy[:, None]


# -- the mesh: unit building (length, width 1, walls 1, roof rise 1 scaled per building) -------------
# Walls: base corners 0-3 (counter-clockwise from above, x along the ridge), eaves 4-7, ridge ends 8-9.
_WALL_V = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0],
                    [-0.5, -0.5, 1], [0.5, -0.5, 1], [0.5, 0.5, 1], [-0.5, 0.5, 1],
                    [-0.5, 0.0, 2], [0.5, 0.0, 2]], float)  # fmt: skip
_WALL_F = np.array([[0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6],  # the long sides
                    [1, 2, 6], [1, 6, 5], [5, 6, 9],  # the east gable end
                    [3, 0, 4], [3, 4, 7], [7, 4, 8]])  # fmt: skip
_ROOF_V = _WALL_V[4:]  # eaves 0-3, ridge ends 4-5
_ROOF_F = np.array([[0, 1, 5], [0, 5, 4], [2, 3, 4], [2, 4, 5]])


def _place(unit: np.ndarray, b: Buildings) -> np.ndarray:
    """The unit vertices ``unit`` (V, 3) set on every building: (N, V, 3)."""
    length, width, walls, rise = (b.size_m[:, i, None] for i in range(4))
    x = unit[None, :, 0] * length
    y = unit[None, :, 1] * width
    z = np.where(unit[None, :, 2] <= 1.0, unit[None, :, 2] * (walls + SINK_M), walls + SINK_M + rise)
    c, s = np.cos(b.yaw_rad)[:, None], np.sin(b.yaw_rad)[:, None]
    return np.stack([c * x - s * y, s * x + c * y, z], -1) + b.xyz[:, None, :]


def merged_mesh(b: Buildings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All buildings as one mesh: vertices (N, 3) float32, triangles (F, 3) uint32 (wound
    counter-clockwise seen from outside) and per-vertex albedo (N, 3) float32."""
    n = len(b)
    verts, faces, colours, base = [], [], [], 0
    for unit, tris, rgb in ((_WALL_V, _WALL_F, b.wall_rgb), (_ROOF_V, _ROOF_F, b.roof_rgb)):
        per = len(unit)
        verts.append(_place(unit, b).reshape(-1, 3))
        faces.append((tris[None] + (base + per * np.arange(n))[:, None, None]).reshape(-1, 3))
        colours.append(np.repeat(rgb, per, axis=0))
        base += n * per
    return (np.concatenate(verts).astype(np.float32), np.concatenate(faces).astype(np.uint32),
            np.concatenate(colours).astype(np.float32))  # fmt: skip
