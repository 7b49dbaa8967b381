"""The ground as triangle meshes in numpy, one definition for every renderer (Blender and Mitsuba
both build their meshes from these arrays, so both render the same world).

The earth is a camera-centred spherical cap reaching past the horizon of the
highest frame, or a huge flat polar disc with small triangles near the camera (texture
coordinates stay precise in float32 there); hills are a polar height field around the start,
fine near and coarse far, faded into the datum at its rim; an urban edge is boxes in a band
across the flight path. The earth's curvature everywhere is ``scenes.horizon.Earth.drop_m``.
Axes: x east, y north, z up.
"""

from __future__ import annotations

import math

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.spec import SequenceSpec
from horizon_bench.scenes.terrain import height_m

FLAT_EARTH_HALF_SIZE_M = 2e8  # its edge lies h / size below the horizon: < 0.05 px for h f < 1e7 px m
CAP_RINGS, CAP_SEGMENTS = 160, 1024
RELIEF_RINGS, RELIEF_SEGMENTS = 256, 768
RELIEF_GAP_M = 0.05  # the earth lies this far under the hills' faded rim, so the two never fight
BUILDINGS_CENTRE_M = 3000.0  # the urban band's centre, along the heading from the start
FLAT_RINGS, FLAT_SEGMENTS = 96, 256
FLAT_INNER_M = 5.0
RELIEF_REACH_M = 80_000.0
RELIEF_INNER_M = 20.0
RELIEF_FADE = 0.3  # the outer share of the reach over which hills fade into the datum


def polar_triangles(rings: int, segments: int) -> np.ndarray:
    """Triangles (F, 3) of a polar grid: vertex 0 the apex, then ``rings`` rings of ``segments``,
    wound counter-clockwise seen from above (normals up)."""
    seg = np.arange(segments)
    nxt = (seg + 1) % segments
    fan = np.stack([np.zeros(segments, int), 1 + seg, 1 + nxt], -1)
    r = np.arange(rings - 1)[:, None]
    a = 1 + r * segments + seg
    b = 1 + r * segments + nxt
    c, d = b + segments, a + segments
    quads = np.stack([a, b, c, d], -1).reshape(-1, 4)
    tris = np.concatenate([quads[:, [0, 2, 1]], quads[:, [0, 3, 2]]])
    return np.concatenate([fan, tris]).astype(np.uint32)


def _polar_vertices(radii: np.ndarray, z: np.ndarray, segments: int, apex_z: float = 0.0) -> np.ndarray:
    phi = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    x = radii[:, None] * np.cos(phi)
    y = radii[:, None] * np.sin(phi)
    zz = np.broadcast_to(np.asarray(z, float).reshape(len(radii), -1), x.shape)
    ring = np.stack([x, y, zz], -1).reshape(-1, 3)
    return np.concatenate([[[0.0, 0.0, apex_z]], ring])


def earth_mesh(spec: SequenceSpec) -> tuple[np.ndarray, np.ndarray]:
    """The earth around a camera at horizontal (0, 0): vertices (N, 3) and triangles (F, 3)."""
    world = spec.world
    if world.earth == "flat":
        s = FLAT_EARTH_HALF_SIZE_M
        radii = FLAT_INNER_M * (s / FLAT_INNER_M) ** (np.arange(FLAT_RINGS) / (FLAT_RINGS - 1))
        # The disc's rim chords lie inside its radius: push the rim out so they reach s.
        radii[-1] /= math.cos(math.pi / FLAT_SEGMENTS)
        return _polar_vertices(radii, np.zeros(FLAT_RINGS), FLAT_SEGMENTS), polar_triangles(FLAT_RINGS, FLAT_SEGMENTS)
    earth = world.model()
    r = earth.effective_radius_m
    top = 3000.0 + 2.0 * spec.terrain.relief_height_m
    theta_max = 1.05 * math.acos(r / (r + top))
    # Rings dense enough that chords sag far below a pixel at the horizon.
    theta = theta_max * (np.arange(1, CAP_RINGS + 1) / CAP_RINGS) ** 1.5
    radii = r * np.sin(theta)
    verts = _polar_vertices(radii, -earth.drop_m(radii), CAP_SEGMENTS)
    return verts, polar_triangles(CAP_RINGS, CAP_SEGMENTS)


def relief_mesh(spec: SequenceSpec) -> tuple[np.ndarray, np.ndarray] | None:
    """Hills in world coordinates, the same for every frame: vertices (N, 3) with their full
    height (faded at the rim; a renderer lowers them by the curvature, ``scenes.terrain.relief_z_m``)
    and triangles; None for terrain without relief."""
    t = spec.terrain
    if t.relief_height_m == 0.0 or t.kind == "sea":
        return None
    reach = RELIEF_REACH_M
    radii = RELIEF_INNER_M * (reach / RELIEF_INNER_M) ** (np.arange(RELIEF_RINGS) / (RELIEF_RINGS - 1))
    verts = _polar_vertices(radii, np.zeros(RELIEF_RINGS), RELIEF_SEGMENTS)
    fade = np.clip((reach - np.hypot(verts[:, 0], verts[:, 1])) / (RELIEF_FADE * reach), 0.0, 1.0)
    verts[:, 2] = height_m(t, spec.seed, verts[:, 0], verts[:, 1]) * fade
    return verts, polar_triangles(RELIEF_RINGS, RELIEF_SEGMENTS)


def relief_surface_m(spec: SequenceSpec, east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
    """Height (m above the datum, before the earth's curvature) of :func:`relief_mesh`'s surface at
    world positions: the mesh's triangles interpolated linearly, so what stands on it touches the
    drawn hills (``scenes.terrain.height_m`` is exact only at the vertices); 0 without relief."""
    x, y = np.broadcast_arrays(np.asarray(east_m, float), np.asarray(north_m, float))
    t = spec.terrain
    if t.relief_height_m == 0.0 or t.kind == "sea":
        return np.zeros(x.shape)
    r, n = np.hypot(x, y), RELIEF_SEGMENTS
    ratio = math.log(RELIEF_REACH_M / RELIEF_INNER_M) / (RELIEF_RINGS - 1)
    k = np.clip(np.floor(np.log(np.maximum(r, RELIEF_INNER_M) / RELIEF_INNER_M) / ratio), 0, RELIEF_RINGS - 2)
    j = np.floor(np.mod(np.arctan2(y, x), 2 * math.pi) / (2 * math.pi / n)) % n

    def corner(ring, seg):
        rad, phi = RELIEF_INNER_M * np.exp(ring * ratio), 2 * math.pi * seg / n
        cx, cy = rad * np.cos(phi), rad * np.sin(phi)
        fade = np.clip((RELIEF_REACH_M - rad) / (RELIEF_FADE * RELIEF_REACH_M), 0.0, 1.0)
        return cx, cy, height_m(t, spec.seed, cx, cy) * fade

    a, b, c, d = corner(k, j), corner(k, j + 1), corner(k + 1, j + 1), corner(k + 1, j)
    best, z = np.full(x.shape, -np.inf), np.zeros(x.shape)
    for p, q, s in ((a, c, b), (a, d, c)):  # the quad's two triangles, as polar_triangles splits it
        det = (q[1] - s[1]) * (p[0] - s[0]) + (s[0] - q[0]) * (p[1] - s[1])
        w0 = ((q[1] - s[1]) * (x - s[0]) + (s[0] - q[0]) * (y - s[1])) / det
        w1 = ((s[1] - p[1]) * (x - s[0]) + (p[0] - s[0]) * (y - s[1])) / det
        w2 = 1.0 - w0 - w1
        inside = np.minimum(np.minimum(w0, w1), w2)
        take = inside > best  # the triangle the point lies in (or, along a chord, the nearest)
        z = np.where(take, w0 * p[2] + w1 * q[2] + w2 * s[2], z)
        best = np.maximum(best, inside)
    # Inside the innermost ring (a fan around the start) the height field itself.
    return np.where(r < RELIEF_INNER_M, height_m(t, spec.seed, x, y), z)


def buildings_centre(spec: SequenceSpec) -> tuple[float, float]:
    """(east, north) of the urban band's centre."""
    heading = math.radians(spec.flight.heading_deg)
    return BUILDINGS_CENTRE_M * math.sin(heading), BUILDINGS_CENTRE_M * math.cos(heading)


def buildings_mesh(spec: SequenceSpec) -> tuple[np.ndarray, np.ndarray] | None:
    """An urban edge: boxes (vertices (N, 3), quads (F, 4), five faces each, no floor, each wound
    counter-clockwise seen from outside, so its normal points out) in a band across the flight
    path ahead of the start, standing on the terrain; None without buildings."""
    t = spec.terrain
    if t.kind != "urban-edge" or t.building_density == 0.0:
        return None
    gen = rng(spec.seed, "terrain", "buildings")
    heading = math.radians(spec.flight.heading_deg)
    fwd = np.array([math.sin(heading), math.cos(heading)])  # (east, north)
    side = np.array([fwd[1], -fwd[0]])
    depth, width, start = 3000.0, 6000.0, 1500.0
    footprint = 25.0**2
    count = int(min(20000, t.building_density * depth * width / footprint / 2.5))
    along = start + gen.uniform(0, depth, count) ** 1.0
    across = gen.uniform(-width / 2, width / 2, count)
    size = gen.uniform(12.0, 40.0, (count, 2))
    height = np.maximum(3.0, t.building_height_m * gen.lognormal(0.0, 0.4, count))
    centre = along[:, None] * fwd + across[:, None] * side
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * 0.5
    verts, faces = [], []
    for i in range(count):
        xy = centre[i] + (corners * size[i]) @ np.stack([fwd, side])
        z0 = float(height_m(t, spec.seed, centre[i, 0], centre[i, 1])) - 1.0
        v = np.concatenate([np.c_[xy, np.full(4, z0)], np.c_[xy, np.full(4, z0 + 1.0 + height[i])]])
        b = 8 * i
        verts.append(v)
        # The footprint's corners run clockwise seen from above (``side`` is to the right of ``fwd``).
        faces.append(b + np.array([[0, 4, 5, 1], [1, 5, 6, 2], [2, 6, 7, 3], [3, 7, 4, 0], [4, 7, 6, 5]]))
    return np.concatenate(verts), np.concatenate(faces)


def quads_to_triangles(quads: np.ndarray) -> np.ndarray:
    """Triangles (2F, 3) of quads (F, 4), each split along its first diagonal, winding kept."""
    q = np.asarray(quads)
    return np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.uint32)
