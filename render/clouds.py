"""Cloud layers in numpy, one definition for every renderer (Blender and Mitsuba build the same
geometry and textures from these arrays, so both render the same clouds).

A cloud deck is two horizontal sheets, at ``sky.cloud_base_m`` and ``sky.cloud_top_m`` above the
datum, on spheres concentric with the earth's (``scenes.horizon.Earth.drop_m``) around the flight's
start, so a deck above the aircraft shows above the horizon and one below it covers the ground and
stands along the horizon. Both sheets share one seeded, periodic opacity tile (a field whose
spectrum and edge softness depend on ``sky.cloud_kind``): the share of the area with opacity above
:data:`SKY_OPACITY` is ``sky.cloud_cover``. A camera ray whose first such hit is a cloud labels its
pixel as sky; through a thinner edge it labels what lies behind. The sheets are white and diffuse;
the base's albedo greys where the cloud is thick. A real cloud's base is lit mostly from above,
by the sunlight and skylight that diffuse through the cloud: seen from below, the base sheet emits
that light (:func:`underside_radiance`), ``T E / pi`` for the irradiance ``E`` on the cloud's top
and the two-stream diffuse transmission ``T = 1 / (1 + 3/4 (1 - g) tau)`` of a conservatively
scattering layer of optical depth ``tau`` (:data:`TAU_EDGE` at the cloud's edge to :data:`TAU_THICK`
where it is thickest) and asymmetry ``g`` (:data:`ASYMMETRY`, water droplets in visible light).
Without it the bases, lit only by the ground, came out at a third of the sky's brightness: dark grey
blobs that no real footage shows. Tile row 0 lies at v = 0; u runs east (x), v north (y), one
unit per :attr:`CloudDeck.period_m`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.render.ground_mesh import polar_triangles
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.spec import SequenceSpec, SkySpec

SKY_OPACITY = 0.5  # a ray's hit on cloud of opacity above this labels the pixel as sky
TILE_TEXELS = 1024
TILE_M = 24_000.0  # the opacity tile's period: many cells per tile, no repeat within a view's near field
CLOUD_ALBEDO = 0.85  # a cloud top reflects most visible light, about white
BASE_SHADE = 0.3  # the share of the base's albedo a fully thick cloud loses (the tone varies across a base)
ASYMMETRY = 0.85  # the mean cosine of scattering by cloud droplets in visible light
TAU_EDGE, TAU_THICK = 10.0, 60.0  # optical depth at a cloud's edge and where the deck's field peaks
REACH_VISIBILITIES = 10.0  # beyond this many haze visibilities a cloud shows exp(-10) of itself
MAX_ALTITUDE_M = 3000.0  # the highest flight (scenes.spec.FlightSpec), which sees the farthest clouds
FLIGHT_MARGIN_M = 20_000.0  # the sheets are centred on the start; the flight wanders this far
RINGS, SEGMENTS = 128, 256


@dataclass(frozen=True)
class CloudKind:
    """A kind's field: cell size (m), elongation of the cells (rolls: > 1), edge softness (in
    standard deviations of the field), the largest wavelength kept (in cells) and the spectrum's
    amplitude slope (steeper: rounder cells, less ragged edges)."""

    cell_m: float
    elongation: float
    edge: float
    largest_cells: float
    slope: float


KINDS = {
    "cumulus": CloudKind(cell_m=1200.0, elongation=1.0, edge=0.15, largest_cells=2.0, slope=2.2),
    "stratocumulus": CloudKind(cell_m=700.0, elongation=2.0, edge=0.3, largest_cells=2.0, slope=2.0),
    "overcast": CloudKind(cell_m=3000.0, elongation=1.0, edge=0.6, largest_cells=4.0, slope=2.2),
}


@dataclass(frozen=True)
class CloudDeck:
    """One deck's textures, float32: ``opacity`` (N, N) in [0, 1], the sheets' albedo (N, N, 3) and
    ``transmission`` (N, N), the share of the irradiance on the cloud's top that diffuses out of its base."""

    opacity: np.ndarray
    base_albedo: np.ndarray
    top_albedo: np.ndarray
    transmission: np.ndarray
    period_m: float
    base_m: float
    top_m: float


def cloud_deck(sky: SkySpec, seed: int, texels: int = TILE_TEXELS) -> CloudDeck | None:
    """The deck of ``sky`` for the sequence ``seed``: None when its cover is 0."""
    if sky.cloud_cover <= 0.0:
        return None
    field = cloud_field(sky.cloud_kind, seed, texels)
    opacity, thickness = opacity_and_thickness(field, sky.cloud_cover, KINDS[sky.cloud_kind].edge)
    top = np.full((texels, texels, 3), CLOUD_ALBEDO, np.float32)
    base = (CLOUD_ALBEDO * (1.0 - BASE_SHADE * thickness))[..., None].repeat(3, -1).astype(np.float32)
    tau = TAU_EDGE + (TAU_THICK - TAU_EDGE) * thickness
    transmission = diffuse_transmission(tau).astype(np.float32)
    return CloudDeck(opacity.astype(np.float32), base, top, transmission, TILE_M, sky.cloud_base_m, sky.cloud_top_m)


def diffuse_transmission(tau: np.ndarray | float, g: float = ASYMMETRY) -> np.ndarray:
    """The share of diffuse light a non-absorbing layer of optical depth ``tau`` lets through (the
    two-stream approximation): ``1 / (1 + 3/4 (1 - g) tau)``."""
    return 1.0 / (1.0 + 0.75 * (1.0 - g) * np.asarray(tau, np.float64))


def underside_radiance(deck: CloudDeck, irradiance_rgb: np.ndarray) -> np.ndarray:
    """The radiance (N, N, 3; W m^-2 sr^-1 in the renderers' units) the base sheet emits downwards
    where it is cloud, for the horizontal irradiance ``irradiance_rgb`` (3,) on the deck's top:
    ``transmission E / pi``, spread evenly over the lower hemisphere (a thick cloud's base is about
    Lambertian). Multiply by the opacity where the sheet is partly clear."""
    e = np.asarray(irradiance_rgb, np.float64).reshape(3)
    return (deck.transmission[..., None] * (e / math.pi)).astype(np.float32)


def cloud_field(kind: str, seed: int, texels: int = TILE_TEXELS) -> np.ndarray:
    """A periodic field (N, N) of unit variance over :data:`TILE_M`: white noise filtered to
    wavelengths from a few cells (``largest_cells``) down to two texels with a power-law
    amplitude (``slope``), the cells stretched along a seeded direction by ``elongation``."""
    k = KINDS[kind]
    gen = rng(seed, "clouds", kind)
    angle = gen.uniform(0.0, math.pi)
    white = gen.standard_normal((texels, texels))
    texel_m = TILE_M / texels
    fy, fx = np.meshgrid(np.fft.fftfreq(texels, texel_m), np.fft.rfftfreq(texels, texel_m), indexing="ij")
    along = fx * math.cos(angle) + fy * math.sin(angle)
    across = -fx * math.sin(angle) + fy * math.cos(angle)
    f = np.hypot(along * k.elongation, across)  # cycles per metre, stretched: rolls along ``angle``
    lowest = 1.0 / (k.largest_cells * k.cell_m)
    keep = (f >= lowest) & (np.hypot(fx, fy) <= 0.5 / texel_m)
    amplitude = np.where(keep, (np.maximum(f, lowest) * k.cell_m) ** -k.slope, 0.0)
    field = np.fft.irfft2(np.fft.rfft2(white) * amplitude, s=(texels, texels))
    return (field - field.mean()) / field.std()


def opacity_and_thickness(field: np.ndarray, cover: float, edge: float) -> tuple[np.ndarray, np.ndarray]:
    """Opacity in [0, 1], crossing :data:`SKY_OPACITY` at the field's ``1 - cover`` quantile (so
    that share ``cover`` of the texels is cloud) over ``edge`` standard deviations, and thickness in
    [0, 1] rising from that edge to the field's peak."""
    level = float(np.quantile(field, 1.0 - cover)) if cover < 1.0 else float(field.min()) - edge
    opacity = np.clip(SKY_OPACITY + (field - level) / edge, 0.0, 1.0)
    thickness = np.clip((field - level) / max(float(field.max()) - level, 1e-9), 0.0, 1.0)
    return opacity, np.sqrt(thickness)


def tile_lookup(tile: np.ndarray, period_m: float, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """Bilinear lookup of a tile at world positions, repeating, texel centres at (i + 0.5) / n of
    the period, rows along y: what both renderers' texture filters do."""
    n = tile.shape[0]
    fx, fy = np.asarray(x_m) / period_m * n - 0.5, np.asarray(y_m) / period_m * n - 0.5
    x0, y0 = np.floor(fx), np.floor(fy)
    ax, ay = fx - x0, fy - y0
    i0, j0 = y0.astype(int) % n, x0.astype(int) % n
    i1, j1 = (i0 + 1) % n, (j0 + 1) % n
    top = tile[i0, j0] * (1 - ax) + tile[i0, j1] * ax
    bottom = tile[i1, j0] * (1 - ax) + tile[i1, j1] * ax
    return top * (1 - ay) + bottom * ay


def sheet_reach_m(spec: SequenceSpec, altitude_m: float) -> float:
    """How far from the start a sheet at ``altitude_m`` must reach: to where the highest camera's
    view of it grazes the curved earth's sheet, or where the haze has hidden it, whichever is nearer."""
    hazed = REACH_VISIBILITIES * 1000.0 * spec.sky.haze_visibility_km
    earth = spec.world.model()
    if earth.kind == "flat":
        return hazed + FLIGHT_MARGIN_M
    grazing = earth.horizon_distance_m(altitude_m) + earth.horizon_distance_m(MAX_ALTITUDE_M)
    return min(hazed, grazing) + FLIGHT_MARGIN_M


def sheet_mesh(spec: SequenceSpec, altitude_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A cloud sheet at ``altitude_m``: vertices (N, 3) of a polar grid around the start (x east,
    y north, z up), dense near it and coarse far, on the sphere concentric with the earth's (whose
    sagitta at radius ``R' + altitude`` is ``Earth.drop_m``'s), and triangles (F, 3) wound
    counter-clockwise seen from above."""
    reach = sheet_reach_m(spec, altitude_m)
    radii = reach * (np.arange(1, RINGS + 1) / RINGS) ** 2
    radii[-1] /= math.cos(math.pi / SEGMENTS)  # the rim's chords reach the full radius
    phi = np.linspace(0.0, 2.0 * math.pi, SEGMENTS, endpoint=False)
    x = (radii[:, None] * np.cos(phi)).ravel()
    y = (radii[:, None] * np.sin(phi)).ravel()
    earth = spec.world.model()
    shell = Earth(earth.kind, earth.effective_radius_m + altitude_m) if earth.kind != "flat" else earth
    z = altitude_m - shell.drop_m(np.hypot(x, y))
    verts = np.concatenate([[[0.0, 0.0, altitude_m]], np.stack([x, y, z], -1)])
    return verts, polar_triangles(RINGS, SEGMENTS)


def sheets(spec: SequenceSpec, deck: CloudDeck) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """The deck's two sheets as (name, vertices, triangles, albedo tile), base first."""
    out = []
    for name, altitude, albedo in (("clouds-base", deck.base_m, deck.base_albedo),
                                   ("clouds-top", deck.top_m, deck.top_albedo)):  # fmt: skip
        verts, tris = sheet_mesh(spec, altitude)
        out.append((name, verts, tris, albedo))
    return out
