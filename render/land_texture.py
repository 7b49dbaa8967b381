"""The rich land (``TerrainSpec.ground_detail = "rich"``) as three seeded periodic tiles in numpy,
the one source of the land's albedo for every renderer (Mitsuba: ``render.mitsuba.land``;
Blender: image textures in ``render.blender.materials``).

All three are mapped by world position in metres, x east (u) and y north (v), tile row 0 at v = 0,
bilinear between texel centres at ``(i + 0.5) / n`` of a period, repeating:

    albedo = lerp(fields(x / P) * detail_0(x / D), WOODS_RGB * detail_1(x / D), woods(x / V))

- ``fields`` (period P = ``FIELDS_PER_TILE`` fields): rectangular parcels in farm blocks of random
  orientation, of crops, pasture, ploughed soil and stubble, with tramlines, swaths and plough
  passes inside them, hedgerows along some field edges, and tracks, roads and hedges along the
  blocks' edges;
- ``detail`` (period D, about ``DETAIL_PERIOD_M``, P / D a whole number): the grain below the
  fields' texels, channel 0 for fields (crop clumps, soil), channel 1 for tree crowns;
- ``woods`` (period V = ``WOODS_RATIO`` P, incommensurate with P, so the two never repeat
  together): the woods' cover, 0..1.

Luminance (``core.images.LUMA``) of the fields' albedo lies in ``FIELD_LUMINANCE``, of woods in
``WOODS_LUMINANCE`` (visible albedos of vegetation and soil). ``TerrainSpec.land_cover`` picks
the fields' palette (:data:`PALETTES`): "summer" as above, or "snow", fields of snow in
``SNOW_LUMINANCE`` with dark hedges, fences, roads and trodden tracks, under the same woods (the
formula and ``WOODS_RGB`` are the same for both, so the renderers need nothing of their own).
A fourth array, ``hedges`` (the hedgerows' cover on the fields' texels), is the layout that
``render.vegetation`` plants tree lines on; it is already part of ``fields``' colour.

Building the tiles takes seconds, so a renderer reads them through :func:`cached_land_tiles`:
one ``.npz`` per terrain and seed in ``SEQ/cache/`` (as the baked sky, ``render.mitsuba.sky``).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from dataclasses import dataclass
from dataclasses import fields as dataclass_fields
from pathlib import Path

import numpy as np
from horizon_bench.core.files import atomic_write_bytes
from horizon_bench.core.images import LUMA
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.spec import SequenceSpec, TerrainSpec
from scipy.spatial import cKDTree

FIELDS_PER_TILE = 64
FIELD_TEXELS = 2048
DETAIL_PERIOD_M = 96.0
DETAIL_TEXELS = 1024
WOODS_RATIO = (np.sqrt(5.0) - 1.0) / 2.0  # irrational: fields and woods never repeat together
WOODS_TEXELS = 1024
# Measured against real footage (results/real-footage/): with fields of 0.04-0.25 the sky stood only
# about 1.8 times brighter than the land, and no tone curve put both the contrast and the sky's
# gradient inside real footage's range; aerial farmland reads darker than a flat albedo (canopy
# self-shadowing, oblique views, woodland), so the fields are 0.7 of that and woods cover a quarter.
FIELD_LUMINANCE = (0.028, 0.175)
WOODS_LUMINANCE = (0.03, 0.08)
WOODS_COVER = {"plains": 0.25, "hills": 0.25, "mixed": 0.25, "urban-edge": 0.25, "sea": 0.0}
FIELD_GRAIN, CROWN_GRAIN = 0.12, 0.4  # amplitude of the detail multipliers (tanh-bounded)
# Bumped whenever the tiles' formula changes, so a cached tile of an older formula is never read.
TILES_REVISION = 2  # the cache key also holds the terrain (land_cover among it, where not "summer")
FULL_WIDTH_PX = 640  # from this image width up the tiles have their full texels
MAX_SHRINK = 8


def _chroma(r: float, g: float, b: float) -> np.ndarray:
    """An RGB colour scaled to luminance 1, so a tone is a luminance times it."""
    c = np.array([r, g, b])
    return c / (c @ LUMA)


# Land cover classes: (share of fields, middle luminance, colour).
CLASSES = (
    (0.35, 0.06, _chroma(0.55, 1.1, 0.35)),  # growing crop
    (0.30, 0.07, _chroma(0.7, 1.08, 0.45)),  # pasture
    (0.15, 0.063, _chroma(1.25, 0.95, 0.75)),  # ploughed soil
    (0.20, 0.126, _chroma(1.2, 0.97, 0.6)),  # stubble, ripe cereal
)
WOODS_RGB = 0.05 * _chroma(0.6, 1.1, 0.4)
HEDGE_RGB, HEDGE_HALF_M = 0.0315 * _chroma(0.6, 1.1, 0.4), 2.5
TRACK_RGB, TRACK_HALF_M = 0.14 * _chroma(1.15, 1.0, 0.8), 2.0
ROAD_RGB, ROAD_HALF_M = 0.063 * _chroma(1.0, 1.0, 1.0), 3.5
# Winter: snow reflects 0.6-0.9 of visible light fresh, less where wind-packed, thin over stubble or
# ploughed soil, or trodden; roads are cleared (wet asphalt), hedges and fences stand dark above it.
SNOW_LUMINANCE = (0.3, 0.9)
SNOW_CLASSES = (
    (0.45, 0.78, _chroma(0.96, 1.0, 1.06)),  # fresh snow
    (0.30, 0.68, _chroma(0.95, 1.0, 1.04)),  # wind-packed, older snow
    (0.15, 0.52, _chroma(1.05, 1.0, 0.92)),  # thin snow, stubble showing
    (0.10, 0.40, _chroma(1.08, 1.0, 0.9)),  # thin snow over ploughed soil
)
SNOW_GRAIN = 0.05  # snow's grain below the fields' texels is weaker than crops'
SNOW_TRACK_RGB, SNOW_ROAD_RGB = 0.5 * _chroma(1.02, 1.0, 0.96), 0.05 * _chroma(1.0, 1.0, 1.0)
FENCE_RGB, FENCE_HALF_M = 0.04 * _chroma(1.1, 1.0, 0.85), 0.4


@dataclass(frozen=True)
class Palette:
    """The fields' colours of one land cover: classes (share, middle luminance, colour), the range
    of the fields' luminance, the edges' colours, the grain's amplitude, the share of field edges
    with a fence (drawn in colour only: no trees stand on it) and the woods' cover relative to
    ``WOODS_COVER``."""

    classes: tuple
    luminance: tuple[float, float]
    hedge_rgb: np.ndarray
    track_rgb: np.ndarray
    road_rgb: np.ndarray
    grain: float
    fences: float
    woods: float


PALETTES = {
    "summer": Palette(CLASSES, FIELD_LUMINANCE, HEDGE_RGB, TRACK_RGB, ROAD_RGB, FIELD_GRAIN, 0.0, 1.0),
    # Half the summer's woods: dark on white, a quarter of the land under them would give the land
    # more texture than real winter footage shows (ground_edges above its band at 320x240).
    "snow": Palette(SNOW_CLASSES, SNOW_LUMINANCE, HEDGE_RGB, SNOW_TRACK_RGB, SNOW_ROAD_RGB, SNOW_GRAIN, 0.15, 0.5),
}


@dataclass(frozen=True)
class LandTiles:
    """The three tiles and their periods in metres (float32 arrays, row 0 at v = 0)."""

    fields: np.ndarray  # (N, N, 3) linear RGB albedo
    fields_m: float
    detail: np.ndarray  # (M, M, 3) multipliers: 0 fields, 1 crowns, 2 = 0
    detail_m: float
    woods: np.ndarray  # (K, K) cover in 0..1
    woods_m: float
    hedges: np.ndarray  # (N, N) hedgerows' cover in 0..1 on the fields' texels (period fields_m)

    @property
    def megabytes(self) -> float:
        """Memory of the tiles in MB (10^6 bytes)."""
        return sum(getattr(self, f.name).nbytes for f in dataclass_fields(self) if f.type == "np.ndarray") / 1e6


def periods_m(terrain: TerrainSpec) -> tuple[float, float, float]:
    """(P, D, V): the periods of the fields, detail and woods tiles in metres."""
    p = FIELDS_PER_TILE * terrain.field_size_m
    return p, p / max(1, round(p / DETAIL_PERIOD_M)), p * WOODS_RATIO


def land_tiles(terrain: TerrainSpec, seed: int, field_texels: int = FIELD_TEXELS,
               detail_texels: int = DETAIL_TEXELS, woods_texels: int = WOODS_TEXELS) -> LandTiles:  # fmt: skip
    """The rich land of ``terrain`` for ``seed``; deterministic, periodic in every tile."""
    p, d, v = periods_m(terrain)
    rgb, hedges = _fields(terrain, seed, field_texels, p)
    return LandTiles(
        fields=rgb,
        fields_m=p,
        detail=_detail(seed, detail_texels, d, PALETTES[terrain.land_cover].grain),
        detail_m=d,
        woods=_woods(terrain, seed, woods_texels, v),
        woods_m=v,
        hedges=hedges,
    )


def texels_for(spec: SequenceSpec) -> tuple[int, int, int]:
    """(fields, detail, woods) texels per tile side for ``spec``'s rig: the full counts from
    :data:`FULL_WIDTH_PX` wide images up; narrower images, whose pixels cover more ground, get
    tiles reduced by the same power of two (at most :data:`MAX_SHRINK`), so a small render does
    not pay seconds for texels far finer than its pixels."""
    width = max(c.width for c in spec.rig.cameras)
    shrink = 1 if width >= FULL_WIDTH_PX else min(MAX_SHRINK, 2 ** math.floor(math.log2(FULL_WIDTH_PX / width)))
    return FIELD_TEXELS // shrink, DETAIL_TEXELS // shrink, WOODS_TEXELS // shrink


def tiles_path(root: Path, spec: SequenceSpec) -> Path:
    """Where the tiles of ``spec``'s terrain and seed are cached in the sequence at ``root``."""
    # What the tiles depend on: the terrain (all of it: cheap to hash, and safe when the formula
    # reads another field), the seed, the texel counts and the formula's revision.
    key = json.dumps({"terrain": spec.terrain.model_dump(mode="json"), "seed": spec.seed, "revision": TILES_REVISION,
                      "texels": list(texels_for(spec))}, sort_keys=True)  # fmt: skip
    return Path(root) / "cache" / f"land-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"


def cached_land_tiles(root: Path | None, spec: SequenceSpec) -> LandTiles:
    """:func:`land_tiles` of ``spec`` at :func:`texels_for` its rig, read from ``SEQ/cache/`` when
    made before and written there (atomically) when not; without a ``root``, built afresh."""
    if root is None:
        return land_tiles(spec.terrain, spec.seed, *texels_for(spec))
    path = tiles_path(root, spec)
    if path.is_file():
        with np.load(path) as data:
            return LandTiles(**{f.name: data[f.name] if f.type == "np.ndarray" else float(data[f.name])
                                for f in dataclass_fields(LandTiles)})  # fmt: skip
    tiles = land_tiles(spec.terrain, spec.seed, *texels_for(spec))
    buf = io.BytesIO()
    np.savez(buf, **{f.name: getattr(tiles, f.name) for f in dataclass_fields(LandTiles)})
    atomic_write_bytes(path, buf.getvalue())
    return tiles


def compose(tiles: LandTiles, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """The albedo (..., 3) at world positions (x east, y north, metres): the module's formula."""
    f = _bilinear(tiles.fields, tiles.fields_m, x_m, y_m)
    g = _bilinear(tiles.detail, tiles.detail_m, x_m, y_m)
    w = _bilinear(tiles.woods, tiles.woods_m, x_m, y_m)[..., None]
    return f * g[..., :1] * (1 - w) + WOODS_RGB * g[..., 1:2] * w


def woods_cover(tiles: LandTiles, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """The woods' cover (0..1) at world positions, as :func:`compose` reads it."""
    return _bilinear(tiles.woods, tiles.woods_m, x_m, y_m)


def hedge_cover(tiles: LandTiles, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """The hedgerows' cover (0..1) at world positions, on the fields' texels."""
    return _bilinear(tiles.hedges, tiles.fields_m, x_m, y_m)


def _bilinear(tile: np.ndarray, period: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear lookup, repeating, texel centres at (i + 0.5) / n of the period, rows along y."""
    n = tile.shape[0]
    fx, fy = np.asarray(x) / period * n - 0.5, np.asarray(y) / period * n - 0.5
    x0, y0 = np.floor(fx), np.floor(fy)
    ax, ay = fx - x0, fy - y0
    if tile.ndim == 3:
        ax, ay = ax[..., None], ay[..., None]
    i0, j0 = y0.astype(int) % n, x0.astype(int) % n
    i1, j1 = (i0 + 1) % n, (j0 + 1) % n
    top = tile[i0, j0] * (1 - ax) + tile[i0, j1] * ax
    bottom = tile[i1, j0] * (1 - ax) + tile[i1, j1] * ax
    return top * (1 - ay) + bottom * ay


# -- noise and hashing --------------------------------------------------------------------------
def _band_noise(gen: np.random.Generator, n: int, lo_texels: float, hi_texels: float) -> np.ndarray:
    """Periodic noise (n, n) of unit variance, wavelengths between lo and hi texels, 1/f amplitude."""
    white = gen.standard_normal((n, n))
    k = np.hypot(*np.meshgrid(np.fft.fftfreq(n), np.fft.rfftfreq(n), indexing="ij"))
    band = (k >= 1.0 / hi_texels) & (k <= 1.0 / lo_texels)
    spectrum = np.fft.rfft2(white) * np.where(band, 1.0 / np.maximum(k, 1e-9), 0.0)
    out = np.fft.irfft2(spectrum, s=(n, n))
    return (out - out.mean()) / max(out.std(), 1e-12)


_M1, _M2, _GOLD = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB), np.uint64(0x9E3779B97F4A7C15)


def _hash01(key: int, *ids: np.ndarray) -> np.ndarray:
    """A uniform number in [0, 1) per tuple of integer ids (splitmix64), the same for equal ids."""
    h = np.full(np.broadcast(*ids).shape, np.uint64(key))
    with np.errstate(over="ignore"):
        for i in ids:
            z = h ^ (np.asarray(i).astype(np.int64).astype(np.uint64) + _GOLD)
            z = (z ^ (z >> np.uint64(30))) * _M1
            z = (z ^ (z >> np.uint64(27))) * _M2
            h = z ^ (z >> np.uint64(31))
    return (h >> np.uint64(11)).astype(np.float64) / 2.0**53


def _stripes(x: np.ndarray, period: np.ndarray, width: np.ndarray, texel: np.ndarray) -> np.ndarray:
    """The share of a texel of width ``texel`` centred at ``x`` covered by stripes
    ``[k period, k period + width)``: the exact box filter, so thin lines are not aliased."""

    def inside(z):
        return np.floor(z / period) * width + np.minimum(np.mod(z, period), width)

    return (inside(x + texel / 2) - inside(x - texel / 2)) / texel


def _cover(distance: np.ndarray, half_width: float, texel: float) -> np.ndarray:
    """Share of a texel covered by a band of ``half_width`` around an edge at ``distance``."""
    return np.clip((half_width - distance) / texel + 0.5, 0.0, 1.0)


# -- the tiles ----------------------------------------------------------------------------------
def _fields(terrain: TerrainSpec, seed: int, n: int, period: float) -> np.ndarray:
    gen = rng(seed, "terrain", "land", "fields")
    size, texel = terrain.field_size_m, period / n
    blocks = max(2, FIELDS_PER_TILE // 4)
    grid = np.stack(np.meshgrid(np.arange(blocks), np.arange(blocks), indexing="ij"), -1).reshape(-1, 2)
    seeds = (grid + gen.uniform(0.2, 0.8, grid.shape)) / blocks * period
    angle = gen.uniform(0.0, np.pi, len(seeds))
    width = size * gen.uniform(0.6, 1.3, len(seeds))
    offset = width * gen.uniform(0.0, 1.0, len(seeds))
    keys = [int(k) for k in gen.integers(0, 2**62, 12)]
    moisture = 1.0 + 0.06 * np.tanh(_band_noise(gen, n, 20.0 / texel, 80.0 / texel))
    tree = cKDTree(seeds, boxsize=period)
    out = np.empty((n, n, 3), np.float32)
    hedges = np.empty((n, n), np.float32)
    centres = (np.arange(n) + 0.5) * texel
    for r0 in range(0, n, 256):  # rows in chunks: bounded memory at 2048 texels
        y, x = np.meshgrid(centres[r0 : r0 + 256], centres, indexing="ij")
        pts = np.stack([x.ravel(), y.ravel()], -1)
        i1, i2 = tree.query(pts, k=2, workers=-1)[1].T
        rgb, hedge = _field_rows(pts, seeds, i1, i2, angle, width, offset, keys, size, texel, period,
                                 terrain.field_contrast, moisture[r0 : r0 + 256].ravel(),
                                 PALETTES[terrain.land_cover])  # fmt: skip
        out[r0 : r0 + 256] = rgb.reshape(-1, n, 3)
        hedges[r0 : r0 + 256] = hedge.reshape(-1, n)
    return out, hedges


def _field_rows(pts, seeds, i1, i2, angle, width, offset, keys, size, texel, period, contrast, moisture, palette):
    """The fields' RGB in ``palette`` at points (x, y) whose nearest and second-nearest block seeds
    are i1, i2, and the hedgerows' cover there."""

    def wrap(a):
        return (a + period / 2) % period - period / 2

    d1, d2 = wrap(pts - seeds[i1]), wrap(pts - seeds[i2])
    # Distance to the blocks' common edge (the Voronoi bisector).
    edge_b = ((d2**2).sum(1) - (d1**2).sum(1)) / (2 * np.hypot(*(d2 - d1).T))
    c, s = np.cos(angle[i1]), np.sin(angle[i1])
    u = d1[:, 0] * c + d1[:, 1] * s + offset[i1]
    v = -d1[:, 0] * s + d1[:, 1] * c
    w = width[i1]
    strip = np.floor(u / w)
    length = size * (0.8 + 1.8 * _hash01(keys[0], i1, strip))
    v = v + length * _hash01(keys[1], i1, strip)
    seg = np.floor(v / length)
    fu, fv = u / w - strip, v / length - seg
    ids = (i1, strip, seg)
    # Land cover and tone per field; field_contrast spreads the tone as in the plain look.
    pick = _hash01(keys[2], *ids)
    classes, (lum_lo, lum_hi), grain = palette.classes, palette.luminance, palette.grain
    shares = np.cumsum([cl[0] for cl in classes])
    cls = np.minimum(np.searchsorted(shares, pick, side="right"), len(classes) - 1)
    mids = np.array([cl[1] for cl in classes])[cls]
    tone = np.clip(mids * (1 + contrast * (2 * _hash01(keys[3], *ids) - 1)), lum_lo, lum_hi)
    rgb = tone[:, None] * np.stack([cl[2] for cl in classes])[cls]
    # Work inside a field runs along or across its strip: tramlines, swaths, plough passes.
    along = _hash01(keys[4], *ids) < 0.5
    across = np.where(along, u, v)
    foot = texel * (np.abs(c) + np.abs(s))
    spacing = 12.0 + 12.0 * _hash01(keys[5], *ids)
    tram = _stripes(across, spacing, 1.2, foot)
    swath = 4.0 + 4.0 * _hash01(keys[6], *ids)
    band = _stripes(across, 2 * swath, swath, foot)
    stubble = (1 + 0.1 * (2 * band - 1)) * (1 - 0.2 * tram)
    shade = np.select([cls == 0, cls == 1, cls == 2], [1 - 0.35 * tram, 1 + 0.05 * (2 * band - 1),
                                                       1 + 0.07 * (2 * band - 1)], stubble)  # fmt: skip
    # The detail tile's grain multiplies this by 1 -/+ FIELD_GRAIN: keep the product in range.
    lo, hi = lum_lo / (1 - grain), lum_hi / (1 + grain)
    lum = np.clip(tone * shade * moisture, lo, hi)
    rgb = rgb * (lum / tone)[:, None]
    # Field edges: some carry a hedgerow, a few a track.
    eu, ev = w * np.minimum(fu, 1 - fu), length * np.minimum(fv, 1 - fv)
    kind_u = _hash01(keys[7], i1, strip + (fu > 0.5))
    kind_v = _hash01(keys[8], i1, strip, seg + (fv > 0.5))
    hedge = np.maximum(_cover(eu, HEDGE_HALF_M, texel) * (kind_u < 0.4),
                       _cover(ev, HEDGE_HALF_M, texel) * (kind_v < 0.4))  # fmt: skip
    track = np.maximum(_cover(eu, TRACK_HALF_M, texel) * ((kind_u >= 0.4) & (kind_u < 0.5)),
                       _cover(ev, TRACK_HALF_M, texel) * ((kind_v >= 0.4) & (kind_v < 0.5)))  # fmt: skip
    # Block edges: roads, tracks or hedges.
    kind_b = _hash01(keys[9], np.minimum(i1, i2), np.maximum(i1, i2))
    road = _cover(edge_b, ROAD_HALF_M, texel) * (kind_b < 0.25)
    track = np.maximum(track, _cover(edge_b, TRACK_HALF_M, texel) * ((kind_b >= 0.25) & (kind_b < 0.55)))
    hedge = np.maximum(hedge, _cover(edge_b, HEDGE_HALF_M, texel) * ((kind_b >= 0.55) & (kind_b < 0.85)))
    drawn = [(hedge, palette.hedge_rgb), (track, palette.track_rgb), (road, palette.road_rgb)]
    if palette.fences > 0.0:  # on field edges that carry neither hedge nor track
        top = 0.5 + palette.fences
        fence = np.maximum(_cover(eu, FENCE_HALF_M, texel) * ((kind_u >= 0.5) & (kind_u < top)),
                           _cover(ev, FENCE_HALF_M, texel) * ((kind_v >= 0.5) & (kind_v < top)))  # fmt: skip
        drawn.insert(0, (fence, FENCE_RGB))
    for cover, colour in drawn:
        rgb = rgb * (1 - cover[:, None]) + colour * cover[:, None]
    # What shows as hedge: not where a track or road is drawn over it.
    return rgb, hedge * (1 - track) * (1 - road)


def _detail(seed: int, n: int, period: float, amplitude: float) -> np.ndarray:
    gen = rng(seed, "terrain", "land", "detail")
    texel = period / n
    grain = 1 + amplitude * np.tanh(_band_noise(gen, n, 0.3 / texel, 3.0 / texel))
    crowns = 1 + CROWN_GRAIN * np.tanh(1.2 * _band_noise(gen, n, 1.5 / texel, 8.0 / texel))
    return np.stack([grain, crowns, grain], -1).astype(np.float32)


def _woods(terrain: TerrainSpec, seed: int, n: int, period: float) -> np.ndarray:
    gen = rng(seed, "terrain", "land", "woods")
    share = WOODS_COVER[terrain.kind] * PALETTES[terrain.land_cover].woods
    texel = period / n
    noise = _band_noise(gen, n, terrain.field_size_m / texel, 12 * terrain.field_size_m / texel)
    if share <= 0.0:
        return np.zeros((n, n), np.float32)
    threshold = np.quantile(noise, 1.0 - share)
    slope = np.median(np.hypot(*np.gradient(noise)))  # per texel: the woods' edge spans about one texel
    return np.clip((noise - threshold) / slope + 0.5, 0.0, 1.0).astype(np.float32)
