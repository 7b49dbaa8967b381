"""Trees as 3D geometry (``TerrainSpec.trees``): where they stand, how tall, and their meshes, in
numpy, one definition for both renderers (Blender instances the prototypes on points,
``render.blender.trees``; Mitsuba draws :func:`merged_mesh`, ``render.mitsuba.scene``).

Trees stand where the rich land (``render.land_texture``) draws woods and hedgerows: a jittered
grid inside the woods' cover and on the hedges' cover, read from the tiles themselves. They are
planted only within reach of the flight, where a crown still spans ``MIN_CROWN_PX`` pixels of the
rig's longest focal length from the nearest frame (beyond, the texture's dark woods stand in), at
most ``MAX_TREES`` of them (the largest in the picture first), and only where the top stays below
the geometric horizon from every frame.

The horizon bound: from altitude h above a sphere of effective radius R', a tree of height H on
the datum at horizontal distance d lies below the horizon while
``(h - H) / d + d / 2R' > tan(dip)``; with ``tan(dip) ~ sqrt(2h / R')`` that fails only between
``sqrt(2R') (sqrt(h) -/+ sqrt(H))`` (:func:`horizon_reach_m`): 17.8 km at 100 m for a 25 m tree,
1.7 km at 30 m. On a flat earth a tree lower than the camera is always below it.

Axes: x east, y north, z up (the renderers' world). The curvature: a tree's base is stored
dropped as seen from the origin (``z - d^2 / 2R'``); for a camera at c the drop
``|p - c|^2 / 2R'`` differs from that by ``(p . c) / R' - |c|^2 / 2R'``, linear in p, so one affine
matrix per frame (:func:`curvature_matrix`) moves every tree onto the earth under that camera
(the sagitta's higher terms are under 1e-5 m within 10 km).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from horizon_bench.core.files import atomic_write_bytes
from horizon_bench.core.images import LUMA
from horizon_bench.core.seeding import rng
from horizon_bench.render.ground_mesh import relief_surface_m
from horizon_bench.render.land_texture import TILES_REVISION, WOODS_RGB, LandTiles, hedge_cover, woods_cover
from horizon_bench.scenes.flight import fly
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.labels import LEAD_S, frame_times
from horizon_bench.scenes.spec import SequenceSpec

TREE_HEIGHT_M = (8.0, 25.0)
WOODS_HEIGHT_M, HEDGE_HEIGHT_M = (12.0, 25.0), (8.0, 16.0)
WOODS_SPACING_M = 7.0  # a closed canopy: crowns of 3-8 m radius on a 7 m jittered grid
HEDGE_SPACING_M, HEDGE_KEEP = 4.0, 0.35  # hedgerow trees about every 11 m along a hedge
CONIFER_SHARE = {"woods": 0.3, "hedges": 0.05}
CROWN_RATIO = {0: (0.22, 0.32), 1: (0.14, 0.2)}  # crown radius / height: broadleaf, conifer
ALBEDO_LUMINANCE = (0.03, 0.07)
MIN_CROWN_PX = 1.0
MAX_TREES = 120_000
SINK_M = 0.3  # trunks start this far below the ground, so no tree floats on a chord of the mesh
HORIZON_MARGIN_RAD = 2e-4  # tops stay this far under the horizon (0.2 px at f = 1100 px)
PATH_POINTS = 64  # the flight's frames, thinned to this many, for distances and the bound
KINDS = ("broadleaf", "conifer")
TREES_REVISION = 1  # bumped whenever the planting changes, so no cache of an older one is read


@dataclass(frozen=True)
class Trees:
    """Tree instances (N of them): base (x east, y north, z the ground under it, m), height and
    crown radius (m), turn about the vertical (rad), kind (index into ``KINDS``) and linear RGB albedo."""

    xyz: np.ndarray  # (N, 3) float64
    height_m: np.ndarray  # (N,)
    crown_m: np.ndarray  # (N,)
    yaw_rad: np.ndarray  # (N,)
    kind: np.ndarray  # (N,) int
    albedo: np.ndarray  # (N, 3) float32

    def __len__(self) -> int:
        return len(self.height_m)

    def take(self, keep: np.ndarray) -> Trees:
        """The trees selected by ``keep`` (a boolean mask or indices)."""
        return Trees(*(getattr(self, f)[keep] for f in self.__dataclass_fields__))


def flight_path_m(spec: SequenceSpec, points: int = PATH_POINTS) -> np.ndarray:
    """Camera positions (x east, y north, z up, m) of at most ``points`` of the spec's frames
    (the first and last among them)."""
    t = frame_times(spec)
    traj = fly(spec.flight, spec.duration_s, spec.seed, lead_s=LEAD_S)
    ned = traj.position_m[traj.index_of(t[np.unique(np.linspace(0, len(t) - 1, points).round().astype(int))])]
    return np.stack([ned[:, 1], ned[:, 0], -ned[:, 2]], -1)


def longest_focal_px(spec: SequenceSpec) -> float:
    """The largest focal length (px) among the rig's cameras: the one that resolves trees farthest."""
    return max(max(c.camera.fx, c.camera.fy) for c in spec.rig.model().cameras)


def horizon_reach_m(altitude_m: float, height_m: float, earth: Earth) -> float:
    """The nearest distance (m) at which a tree of ``height_m`` on the datum reaches the geometric
    horizon seen from ``altitude_m`` (the module's bound); infinite when it never does."""
    if earth.kind == "flat":
        return math.inf if height_m < altitude_m else 0.0
    return math.sqrt(2.0 * earth.effective_radius_m) * max(0.0, math.sqrt(altitude_m) - math.sqrt(height_m))


def below_horizon_rad(camera_xyz: np.ndarray, top_xyz: np.ndarray, earth: Earth) -> np.ndarray:
    """How far (rad) points ``top_xyz`` (flat-earth heights, (N, 3)) lie below the geometric
    horizon of a camera at ``camera_xyz`` (z its altitude above the datum): positive below."""
    d = np.hypot(*(top_xyz[:, :2] - camera_xyz[:2]).T)
    h = float(camera_xyz[2])
    drop = earth.drop_m(d)
    depression = np.arctan2(h - (top_xyz[:, 2] - drop), d)
    return depression - (earth.dip_rad(h) if earth.kind != "flat" else 0.0)


def curvature_matrix(earth: Earth, camera_xy: np.ndarray) -> np.ndarray:
    """The affine 4x4 that moves trees stored with :func:`plant_trees`'s drop (as seen from the
    origin) onto the earth as seen from a camera at ``camera_xy`` (x east, y north, m)."""
    m = np.eye(4)
    if earth.kind == "flat":
        return m
    c, r = np.asarray(camera_xy, float)[:2], earth.effective_radius_m
    m[2, :2] = c / r
    m[2, 3] = -float(c @ c) / (2.0 * r)
    return m


def select_in_reach(path: np.ndarray, earth: Earth, base_xyz: np.ndarray, ground_m: np.ndarray, span_m: np.ndarray,
                    top_m: np.ndarray, focal_px: float, *, min_px: float, most: int,
                    eligible: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Which of N objects to build near the flight ``path`` (camera positions, x east, y north, z up,
    m): those ``eligible`` (all when None) whose ``span_m`` (m) covers at least ``min_px`` pixels of
    ``focal_px`` from the nearest frame (the distance from the base ``base_xyz[:, :2]`` at height
    ``ground_m``, m), whose top (``top_m`` above the base's z, m) stays ``HORIZON_MARGIN_RAD`` below
    the geometric horizon from every frame, at most ``most`` of them, the largest in the picture
    first. Returns their indices (ascending) and their bases (K, 3) stored with the curvature drop
    seen from the origin (see :func:`curvature_matrix`)."""
    near = np.full(len(base_xyz), np.inf)
    for cam in path:
        near = np.minimum(near, np.sqrt(np.sum((base_xyz[:, :2] - cam[:2]) ** 2, 1) + (cam[2] - ground_m) ** 2))
    pixels = span_m * focal_px / near
    large = pixels >= min_px
    chosen = np.flatnonzero(large if eligible is None else eligible & large)
    top = base_xyz[chosen] + np.c_[np.zeros((len(chosen), 2)), top_m[chosen]]
    safe = np.ones(len(chosen), bool)
    for cam in path:
        safe &= below_horizon_rad(cam, top, earth) > HORIZON_MARGIN_RAD
    chosen = chosen[safe]
    chosen = np.sort(chosen[np.argsort(-pixels[chosen], kind="stable")[:most]])
    stored = base_xyz[chosen].copy()
    stored[:, 2] -= earth.drop_m(np.hypot(stored[:, 0], stored[:, 1]))
    return chosen, stored


def plant_trees(spec: SequenceSpec, tiles: LandTiles) -> Trees:
    """The trees of ``spec`` on the rich land ``tiles``; deterministic in the spec's seed, base z
    with the curvature drop seen from the origin (see :func:`curvature_matrix`)."""
    path = flight_path_m(spec)
    earth = spec.world.model()
    focal = longest_focal_px(spec)
    gen = rng(spec.seed, "terrain", "trees")
    reach = min(2.0 * TREE_HEIGHT_M[1] * CROWN_RATIO[0][1] * focal / MIN_CROWN_PX, _budget_reach_m(tiles, path))
    lo, hi = path[:, :2].min(0) - reach, path[:, :2].max(0) + reach
    groups = []
    for where, spacing, heights in (("woods", WOODS_SPACING_M, WOODS_HEIGHT_M),
                                    ("hedges", HEDGE_SPACING_M, HEDGE_HEIGHT_M)):  # fmt: skip
        xs, ys = np.arange(lo[0], hi[0], spacing), np.arange(lo[1], hi[1], spacing)
        keep_xy = []
        for r0 in range(0, len(ys), 512):  # rows in chunks: bounded memory over a wide area
            gx, gy = np.meshgrid(xs, ys[r0 : r0 + 512])
            x = gx.ravel() + spacing * gen.uniform(-0.5, 0.5, gx.size)
            y = gy.ravel() + spacing * gen.uniform(-0.5, 0.5, gx.size)
            draw = gen.uniform(0.0, 1.0, x.size)
            if where == "woods":
                inside = woods_cover(tiles, x, y) > draw
            else:  # the draw first: only a share HEDGE_KEEP of the points is looked up
                x, y = x[draw < HEDGE_KEEP], y[draw < HEDGE_KEEP]
                inside = hedge_cover(tiles, x, y) * (1.0 - woods_cover(tiles, x, y)) > 0.5
            keep_xy.append(np.stack([x[inside], y[inside]], -1))
        xy = np.concatenate(keep_xy)
        n = len(xy)
        kind = (gen.uniform(0.0, 1.0, n) < CONIFER_SHARE[where]).astype(int)
        height = gen.uniform(*heights, n)
        ratio = np.where(kind == 0, gen.uniform(*CROWN_RATIO[0], n), gen.uniform(*CROWN_RATIO[1], n))
        groups.append((xy, height, height * ratio, kind))
    xy, height, crown, kind = (np.concatenate(parts) for parts in zip(*groups, strict=True))
    n = len(xy)
    yaw = gen.uniform(0.0, 2.0 * math.pi, n)
    albedo = (gen.uniform(*ALBEDO_LUMINANCE, n)[:, None] * (WOODS_RGB / (WOODS_RGB @ LUMA))).astype(np.float32)
    ground = relief_surface_m(spec, xy[:, 0], xy[:, 1])
    trees = Trees(np.c_[xy, ground - SINK_M], height, crown, yaw, kind, albedo)
    # Seen from the nearest frame: how many pixels the crown spans; the largest first, within budget.
    chosen, stored = select_in_reach(path, earth, trees.xyz, ground, 2.0 * crown, height, focal,
                                     min_px=MIN_CROWN_PX, most=MAX_TREES)  # fmt: skip
    return replace(trees.take(chosen), xyz=stored)


def _budget_reach_m(tiles: LandTiles, path: np.ndarray) -> float:
    """The distance from the flight within which about 1.3 times ``MAX_TREES`` trees stand (the
    tiles' mean cover times the area), so candidates are drawn over no wider an area than needed."""
    woods, hedges = float(tiles.woods.mean()), float(tiles.hedges.mean())
    per_m2 = woods / WOODS_SPACING_M**2 + hedges * HEDGE_KEEP / HEDGE_SPACING_M**2
    length = float(np.sum(np.hypot(*np.diff(path[:, :2], axis=0).T)))
    area = 1.3 * MAX_TREES / max(per_m2, 1e-12)
    return (-length + math.sqrt(length * length + math.pi * area)) / math.pi  # pi r^2 + 2 r L = area


def cached_trees(root: Path | None, spec: SequenceSpec, tiles: LandTiles) -> Trees:
    """:func:`plant_trees`, read from ``SEQ/cache/`` when planted before and written there
    (atomically) when not; without a ``root``, planted afresh."""
    if root is None:
        return plant_trees(spec, tiles)
    # What the planting reads: the world, the terrain, the flight, the frames and the cameras.
    keep = {k: v for k, v in spec.resolved().items() if k not in ("name", "description", "sky", "ahrs")}
    key = json.dumps({**keep, "revision": [TREES_REVISION, TILES_REVISION]}, sort_keys=True)
    path = Path(root) / "cache" / f"trees-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"
    if path.is_file():
        with np.load(path) as data:
            return Trees(*(data[f] for f in Trees.__dataclass_fields__))
    trees = plant_trees(spec, tiles)
    buf = io.BytesIO()
    np.savez(buf, **{f: getattr(trees, f) for f in Trees.__dataclass_fields__})
    atomic_write_bytes(path, buf.getvalue())
    return trees


# -- the prototypes: unit crown radius across, unit height, base at the origin ------------------
def _trunk(half: float, top: float) -> tuple[np.ndarray, np.ndarray]:
    """A square prism (sides only: its top is inside the crown, its foot under the ground)."""
    sq = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    verts = np.concatenate([np.c_[sq, np.zeros(4)], np.c_[sq, np.full(4, top)]])
    quads = np.array([[0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
    return verts, np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])


def _icosahedron() -> tuple[np.ndarray, np.ndarray]:
    g = (1.0 + math.sqrt(5.0)) / 2.0
    v = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g],
                  [0, -1, -g], [0, 1, -g], [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], float)  # fmt: skip
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])  # fmt: skip
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


def prototype(kind: int) -> tuple[np.ndarray, np.ndarray]:
    """The unit mesh of ``KINDS[kind]``: vertices (V, 3) and triangles (F, 3), wound
    counter-clockwise seen from outside. Broadleaf: an icosahedral crown from 0.3 to 1 of the
    height; conifer: a seven-sided cone from 0.12 to 1; each on a trunk."""
    if kind == 0:
        crown, faces = _icosahedron()
        crown = crown * [1.0, 1.0, 0.35 / crown[:, 2].max()] + [0.0, 0.0, 0.65]  # its top at the height
        trunk = _trunk(0.06, 0.5)
    else:
        phi = 2 * math.pi * np.arange(7) / 7
        crown = np.concatenate([np.c_[np.cos(phi), np.sin(phi), np.full(7, 0.12)], [[0, 0, 1.0], [0, 0, 0.12]]])
        i = np.arange(7)
        faces = np.concatenate([np.c_[i, (i + 1) % 7, np.full(7, 7)], np.c_[(i + 1) % 7, i, np.full(7, 8)]])
        trunk = _trunk(0.08, 0.3)
    verts = np.concatenate([crown, trunk[0]])
    return verts, np.concatenate([faces, trunk[1] + len(crown)]).astype(np.uint32)


def instance_vertices(trees: Trees, kind: int) -> np.ndarray:
    """The vertices (n, V, 3) of every tree of ``kind``: the prototype scaled by (crown, crown,
    height), turned by its yaw and set on its base (the transform Blender's instancing applies)."""
    sel = trees.kind == kind
    v = prototype(kind)[0]
    c, s = np.cos(trees.yaw_rad[sel]), np.sin(trees.yaw_rad[sel])
    crown, height = trees.crown_m[sel, None], trees.height_m[sel, None]
    x, y = v[None, :, 0] * crown, v[None, :, 1] * crown
    return np.stack([c[:, None] * x - s[:, None] * y, s[:, None] * x + c[:, None] * y, v[None, :, 2] * height], -1) + \
        trees.xyz[sel, None, :]  # fmt: skip


def merged_mesh(trees: Trees) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All trees as one mesh: vertices (N, 3) float32, triangles (F, 3) uint32 and per-vertex
    albedo (N, 3) float32 (each tree's own)."""
    verts, faces, colours, base = [], [], [], 0
    for kind in range(len(KINDS)):
        v = instance_vertices(trees, kind)
        if not len(v):
            continue
        f = prototype(kind)[1]
        count, per = v.shape[:2]
        faces.append((f[None] + (base + per * np.arange(count))[:, None, None]).reshape(-1, 3))
        verts.append(v.reshape(-1, 3))
        colours.append(np.repeat(trees.albedo[trees.kind == kind], per, axis=0))
        base += count * per
    if not verts:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32), np.zeros((0, 3), np.float32)
    return (np.concatenate(verts).astype(np.float32), np.concatenate(faces).astype(np.uint32),
            np.concatenate(colours).astype(np.float32))  # fmt: skip
