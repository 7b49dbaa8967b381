"""Exact ground-truth horizon for a camera and an attitude, on a flat or a spherical earth.

With ``g`` = world down in the camera frame (unit), a ray ``r`` hits the ground when it points
below the horizontal by at least the dip: ``g . r >= sin(dip) |r|``. On a flat earth the dip is
zero and the horizon is the straight line ``g_x x + g_y y + g_z = 0`` in undistorted normalized
coordinates; on a sphere it is a conic, and its line parameters are the total-least-squares line
through the curve inside the image.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np
from horizon_bench.core.errors import InvalidParameterError, require_finite, require_positive, require_range
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon_curve import DistortedLine
from horizon_bench.scenes.lines import HorizonLine, fit_line_tls

EARTH_RADIUS_M = 6_371_000.0
EarthKind = Literal["flat", "spherical"]
EARTH_KINDS: tuple[str, ...] = get_args(EarthKind)


@dataclass(frozen=True)
class Earth:
    """The ground model: ``flat``, or ``spherical`` of ``radius_m`` with a refraction coefficient.

    Refraction bends rays towards the ground; it is modelled the usual way, as an effective radius
    ``R / (1 - refraction)`` (standard atmosphere: about 0.13).
    """

    kind: EarthKind = "flat"
    radius_m: float = EARTH_RADIUS_M
    refraction: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in EARTH_KINDS:
            raise InvalidParameterError("world.earth", self.kind, f"must be one of {', '.join(EARTH_KINDS)}")
        object.__setattr__(self, "radius_m", require_positive("world.radius_m", self.radius_m))
        object.__setattr__(self, "refraction", require_range("world.refraction", self.refraction, 0.0, 0.9))

    def dip_rad(self, altitude_m: float | None) -> float:
        """Angle of the visible horizon below the horizontal at ``altitude_m`` (0 on a flat earth)."""
        if self.kind == "flat":
            return 0.0
        if altitude_m is None:
            raise InvalidParameterError(
                "altitude_m", None, "is required for a spherical earth (metres above ground, > 0)"
            )
        return dip_angle(altitude_m, self.radius_m, self.refraction)

    @property
    def effective_radius_m(self) -> float:
        """The radius that rays see: ``R / (1 - refraction)`` (the geometric radius without refraction)."""
        return self.radius_m / (1.0 - self.refraction)

    def horizon_distance_m(self, altitude_m: float) -> float:
        """Distance (m) from the camera to the ground at its horizon: the tangent length
        ``sqrt((R' + h)^2 - R'^2)``; infinite on a flat earth."""
        if self.kind == "flat":
            return math.inf
        h = require_positive("altitude_m", altitude_m)
        return math.sqrt(h * (2.0 * self.effective_radius_m + h))

    def drop_m(self, distance_m):
        """How far the ground lies below the tangent plane at a horizontal distance (m): the exact
        sagitta ``d^2 / (R' + sqrt(R'^2 - d^2))`` of the effective sphere; 0 on a flat earth."""
        d2 = np.square(np.asarray(distance_m, float))
        if self.kind == "flat":
            return np.zeros_like(d2)
        r = self.effective_radius_m
        return d2 / (r + np.sqrt(np.maximum(r * r - d2, 0.0)))

    def to_dict(self) -> dict:
        return {"earth": self.kind, "radius_m": self.radius_m, "refraction": self.refraction}


def dip_angle(altitude_m: float, radius_m: float = EARTH_RADIUS_M, refraction: float = 0.0) -> float:
    """Dip of the horizon in radians: ``cos(dip) = R' / (R' + h)``, ``R' = R / (1 - refraction)``."""
    h = require_positive("altitude_m", altitude_m)
    r_eff = require_positive("world.radius_m", radius_m) / (1.0 - refraction)
    # acos loses precision for tiny h; this form is exact: tan(dip) = sqrt(h (2R + h)) / R.
    return math.atan2(math.sqrt(h * (2.0 * r_eff + h)), r_eff)


@dataclass(frozen=True)
class HorizonTruth:
    """The true horizon in one image."""

    line: HorizonLine | None  # None when undefined (looking straight up or down; spherical and unseen)
    visible: bool
    polyline_px: list[np.ndarray] = field(default_factory=list)  # pixel polylines (M, 2) inside the image
    dip_rad: float = 0.0

    @property
    def roll_deg(self) -> float:
        return self.line.roll_deg if self.line else math.nan

    @property
    def pitch_deg(self) -> float:
        return self.line.pitch_deg if self.line else math.nan


def _unit(g: np.ndarray) -> np.ndarray:
    g = np.asarray(g, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InvalidParameterError("down vector", g.tolist(), "must be three finite numbers")
    return g / np.linalg.norm(g)


def flat_horizon_line(g_cam: np.ndarray) -> HorizonLine | None:
    """The flat-earth horizon ``g_x x + g_y y + g_z = 0`` with its normal to the ground."""
    g = _unit(g_cam)
    return HorizonLine.from_homogeneous(g[0], g[1], g[2])


def attitude_from_line(nx, ny, d, body_from_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Aircraft (pitch, roll) in degrees that put the flat-earth horizon on the line
    ``nx x + ny y = d``; the inverse of :func:`flat_horizon_line`. NaN for an all-zero line.

    The line is ``g_x x + g_y y + g_z = 0`` with world down ``g`` in the camera frame, so
    ``g ~ (nx, ny, -d)``; in the body frame ``g = (-sin pitch, cos pitch sin roll, cos pitch cos roll)``.
    """
    g = np.stack([np.asarray(nx, float), np.asarray(ny, float), -np.asarray(d, float)], -1)
    with np.errstate(invalid="ignore", divide="ignore"):  # an all-zero (invalid) line gives NaN
        g /= np.linalg.norm(g, axis=-1, keepdims=True)
    gb = g @ body_from_camera.T
    pitch = np.degrees(np.arcsin(np.clip(-gb[..., 0], -1, 1)))
    roll = np.degrees(np.arctan2(gb[..., 1], gb[..., 2]))
    return pitch, roll


def _cone_basis(g: np.ndarray) -> np.ndarray:
    """Rows e1, e2, g: an orthonormal frame with g = world down."""
    return _cone_bases(g[None])[0]


def _cone_bases(g: np.ndarray) -> np.ndarray:
    """:func:`_cone_basis` of unit vectors (F, 3) -> (F, 3, 3)."""
    helper = np.where((np.abs(g[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = np.cross(g, helper)
    e1 /= np.sqrt(np.sum(e1 * e1, axis=-1, keepdims=True))
    return np.stack([e1, np.cross(g, e1), g], axis=1)


def horizon_ray_cone(g_cam: np.ndarray, dip_rad: float, azimuth_rad: np.ndarray) -> np.ndarray:
    """Unit rays (N, 3), camera frame, at ``dip_rad`` below the horizontal, around world down."""
    return _cone_rays(_cone_basis(_unit(g_cam)), dip_rad, azimuth_rad)


def _cone_rays(basis: np.ndarray, dip_rad, azimuth_rad: np.ndarray) -> np.ndarray:
    """Rays (..., K, 3) at azimuths (..., K) of bases (..., 3, 3) and dips (...,) (or one of each)."""
    return np.stack(_cone_xyz(basis, dip_rad, azimuth_rad), -1)


def _cone_xyz(basis: np.ndarray, dip_rad, azimuth_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The components x, y, z (each (..., K)) of :func:`_cone_rays`."""
    a = np.asarray(azimuth_rad, float)
    c = np.asarray(np.cos(dip_rad), float)[..., None]
    s = np.asarray(np.sin(dip_rad), float)[..., None]
    b = np.asarray(basis, float)[..., None]  # (..., 3, 3, 1): rows e1, e2, g; a column per component
    ca, sa = c * np.cos(a), c * np.sin(a)
    # Written out rather than as a matmul, so that one frame and a batch of frames round alike.
    return tuple(ca * b[..., 0, i, :] + sa * b[..., 1, i, :] + s * b[..., 2, i, :] for i in range(3))


def _cone_inside(camera: Camera, basis: np.ndarray, dip, az: np.ndarray, points: bool = True):
    """(inside, xy, uv) of the cone's rays at azimuths ``az`` (..., K) of bases (..., 3, 3) and
    dips (...,); ``points`` False skips stacking xy and uv (None), which scans never read."""
    rx, ry, rz = _cone_xyz(basis, dip, az)
    front = rz > 1e-9
    z = np.where(front, rz, 1.0)
    x, y = rx / z, ry / z
    r_max = camera.undistorted_corner_radius() * (1.0 + 1e-9)
    u, v = camera.undistorted_to_pixel(x, y)
    inside = front & (x * x + y * y <= r_max * r_max) & camera.contains(u, v)
    if not points:
        return inside, None, None
    return inside, np.stack([x, y], -1), np.stack([u, v], -1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index runs of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(m))
    return list(zip(edges[::2], edges[1::2], strict=True))


def cone_curve(camera: Camera, g_cam: np.ndarray, dip_rad: float, coarse: int = 4096, fine: int = 2048):
    """The horizon curve of a cone of rays, inside the image: lists of undistorted-normalized
    and of pixel polylines, one pair per piece, sampled densely in azimuth."""
    return _cone_curves(camera, _unit(g_cam)[None], np.array([float(dip_rad)]), coarse, fine)[0]


# Frames scanned together: bounds the scan's arrays (frames x coarse samples x 3) to a few MB.
_CHUNK_FRAMES = 32


def _cone_curves(camera: Camera, g: np.ndarray, dips: np.ndarray, coarse: int = 4096, fine: int = 2048):
    """:func:`cone_curve` of frames with unit world-down vectors ``g`` (F, 3) and dips (F,) rad:
    a list of (normalized pieces, pixel pieces), one per frame; every scan and the border's
    bisection run over all frames at once."""
    out = []
    for f0 in range(0, len(g), _CHUNK_FRAMES):
        out += _cone_curves_chunk(camera, g[f0 : f0 + _CHUNK_FRAMES], dips[f0 : f0 + _CHUNK_FRAMES], coarse, fine)
    return out


def _cone_curves_chunk(camera: Camera, g: np.ndarray, dips: np.ndarray, coarse: int, fine: int):
    bases = _cone_bases(g)
    step = 2.0 * math.pi / coarse
    az = np.arange(coarse) * step
    inside = _cone_inside(camera, bases, dips, az, points=False)[0]  # az broadcasts over frames
    pieces = []  # (frame, a0, a1)
    for f, ins in enumerate(inside):
        if not ins.any():
            continue
        if ins.all():
            pieces.append((f, 0.0, 2.0 * math.pi))
            continue
        # Start the scan at an outside sample so that no piece wraps past 2 pi.
        shift = int(np.flatnonzero(~ins)[0])
        rolled = np.roll(ins, -shift)
        pieces += [(f, (i0 + shift - 1) * step, (i1 + shift) * step) for i0, i1 in _runs(rolled)]
    runs = []  # (frame, fine azimuths, i0, i1)
    if pieces:
        frame_of = np.array([f for f, _, _ in pieces])
        az_f = np.stack([np.linspace(a0, a1, fine) for _, a0, a1 in pieces])
        ins_f = _cone_inside(camera, bases[frame_of], dips[frame_of], az_f, points=False)[0]
        for f, a, ins in zip(frame_of, az_f, ins_f, strict=True):
            runs += [(int(f), a, i0, i1) for i0, i1 in _runs(ins) if i1 - i0 >= 2]
    # Close each piece onto the image border: bisect, all ends of all frames at once, between
    # the last outside and the first inside azimuth.
    if runs:
        end_frame = np.repeat([f for f, _, _, _ in runs], 2)
        a_in = np.array([a[i] for _, a, i0, i1 in runs for i in (i0, i1 - 1)])
        a_out = np.array(
            [a[o] if 0 <= o < len(a) else a[i] for _, a, i0, i1 in runs for i, o in ((i0, i0 - 1), (i1 - 1, i1))]
        )
        end_bases, end_dips = bases[end_frame], dips[end_frame]
        for _ in range(32):  # 2^-32 of a fine step: far below a pixel
            mid = 0.5 * (a_in + a_out)
            ok = _cone_inside(camera, end_bases, end_dips, mid[:, None], points=False)[0][:, 0]
            a_in = np.where(ok, mid, a_in)
            a_out = np.where(ok, a_out, mid)
    result: list[tuple[list[np.ndarray], list[np.ndarray]]] = [([], []) for _ in range(len(g))]
    if runs:
        curve_az = [
            np.concatenate([[a_in[2 * j]], a[i0:i1], [a_in[2 * j + 1]]]) for j, (_, a, i0, i1) in enumerate(runs)
        ]
        sizes = [len(c) for c in curve_az]
        point_frame = np.repeat([f for f, _, _, _ in runs], sizes)
        flat = np.concatenate(curve_az)
        _, xy, uv = _cone_inside(camera, bases[point_frame], dips[point_frame], flat[:, None])
        cuts = np.cumsum(sizes)[:-1]
        for (f, _, _, _), p_xy, p_uv in zip(runs, np.split(xy[:, 0], cuts), np.split(uv[:, 0], cuts), strict=True):
            result[f][0].append(p_xy)
            result[f][1].append(p_uv)
    return result


def _length(polyline: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(polyline, axis=0).T)))


def _resample_by_length(pieces: list[np.ndarray], n: int = 4000) -> np.ndarray:
    """Points spaced evenly along the total length of the polylines, so a TLS fit weighs the
    curve, not the sampling."""
    segs = [p for p in pieces if len(p) >= 2]
    lengths = [np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))]) for p in segs]
    total = sum(float(s[-1]) for s in lengths)
    out = []
    for p, s in zip(segs, lengths, strict=True):
        k = max(2, round(n * float(s[-1]) / total)) if total > 0 else 2
        q = np.linspace(0.0, s[-1], k)
        out.append(np.stack([np.interp(q, s, p[:, 0]), np.interp(q, s, p[:, 1])], -1))
    return np.concatenate(out)


def true_horizon(camera: Camera, g_cam: np.ndarray, dip_rad: float = 0.0, spacing_px: float = 2.0) -> HorizonTruth:
    """The true horizon for a camera whose frame sees world down as ``g_cam``.

    ``dip_rad = 0`` is the flat earth: the line is exact and the curve is the degree-5 polynomial.
    Otherwise the curve is the distorted conic and the line is its TLS fit inside the image.
    """
    return true_horizons(camera, np.asarray(g_cam, dtype=float)[None], [dip_rad], spacing_px)[0]


def true_horizons(camera: Camera, g_cams: np.ndarray, dips_rad, spacing_px: float = 2.0) -> list[HorizonTruth]:
    """:func:`true_horizon` of many frames of one camera (world down ``g_cams`` (F, 3), dips
    ``dips_rad`` (F,) in radians); the spherical frames' curves are searched together."""
    g = np.stack([_unit(v) for v in np.asarray(g_cams, dtype=float)]) if len(g_cams) else np.empty((0, 3))
    dips = np.array([require_finite("dip_rad", d) for d in dips_rad], dtype=float)
    if len(dips) != len(g):
        raise InvalidParameterError("dips_rad", len(dips), f"must hold one dip per down vector ({len(g)})")
    out: list[HorizonTruth | None] = [None] * len(g)
    sphere = np.flatnonzero(dips != 0.0)
    for k in np.flatnonzero(dips == 0.0):
        line = flat_horizon_line(g[k])
        if line is None:
            out[k] = HorizonTruth(None, False)
            continue
        curve = DistortedLine.from_line(camera, line).polyline(spacing_px)
        out[k] = HorizonTruth(line, bool(curve), curve, 0.0)
    for k, (pieces_xy, pieces_px) in zip(sphere, _cone_curves(camera, g[sphere], dips[sphere]), strict=True):
        out[k] = _curve_truth(camera, g[k], float(dips[k]), pieces_xy, pieces_px, spacing_px)
    return out  # type: ignore[return-value]  # every frame is filled above


def _curve_truth(camera: Camera, g: np.ndarray, dip: float, pieces_xy, pieces_px, spacing_px: float) -> HorizonTruth:
    """The spherical earth's truth from its cone curve's pieces."""
    if not pieces_xy:
        return HorizonTruth(None, False, [], dip)
    pts = _resample_by_length(pieces_xy)
    # Any direction with g . r > sin(dip) |r| is ground: g's own image (or its direction) is one.
    ground = g[:2] / max(g[2], 1e-9) if g[2] > 0 else pts.mean(0) + g[:2]
    line = fit_line_tls(pts, ground)
    px = [_resample_by_length([p], max(2, int(_length(p) / spacing_px))) for p in pieces_px]
    return HorizonTruth(line, True, px, dip)


def ground_mask_of_rays(rays: np.ndarray, g_cam: np.ndarray, dip_rad: float = 0.0) -> np.ndarray:
    """True where unit rays (..., 3) hit the ground seen with world down ``g_cam`` (3,) and
    horizon dip ``dip_rad`` (radians): :func:`ground_masks_of_rays` for one frame."""
    r = np.asarray(rays, dtype=float)
    return ground_masks_of_rays(r.reshape(-1, 3), _unit(g_cam)[None], np.array([dip_rad]))[0].reshape(r.shape[:-1])


def ground_masks_of_rays(rays: np.ndarray, g_cams: np.ndarray, dip_rad: np.ndarray) -> np.ndarray:
    """Per frame f, True where unit rays (N, 3) hit the ground: ``g_f . r > sin(dip_f)``, with
    world down in the camera ``g_cams`` (F, 3, unit vectors) and each frame's dip ``dip_rad``
    (F,, radians) -> (F, N). The one ground test of the project (labels, sky masks, the
    analytic renderer, the visibility check, the mask error of detections)."""
    g = np.asarray(g_cams, dtype=float)
    sin_dip = np.sin(np.broadcast_to(np.asarray(dip_rad, dtype=float), (len(g),)))
    return g @ np.asarray(rays, dtype=float).T > sin_dip[:, None]


def sky_fractions(camera: Camera, g_cams: np.ndarray, dips_rad) -> np.ndarray:
    """Per frame (world down ``g_cams`` (F, 3), dips ``dips_rad`` (F,) rad), the fraction of the
    pixel centres that are sky by :func:`ground_mask_of_rays`: ``1 - mean(ground)``, exactly.

    Only the pixels of blocks that the horizon may cross are tested one by one: a block whose
    centre ray lies farther from the cone than the block's angular radius is all sky or all ground.
    """
    blocks = _pixel_blocks(camera)
    n = camera.width * camera.height
    g = np.stack([_unit(v) for v in np.asarray(g_cams, dtype=float)]) if len(g_cams) else np.empty((0, 3))
    dips = np.asarray(dips_rad, dtype=float)
    if dips.shape != (len(g),):
        raise InvalidParameterError("dips_rad", dips.shape, f"must hold one dip per down vector ({len(g)})")
    dips = np.array([require_finite("dip_rad", d) for d in dips], dtype=float)
    out = np.empty(len(g))
    for f0 in range(0, len(g), _CHUNK_FRAMES):
        gs, ds = g[f0 : f0 + _CHUNK_FRAMES], dips[f0 : f0 + _CHUNK_FRAMES]
        # |g . r - g . c| <= |r - c| <= radius; the margin covers rounding, far below a pixel's angle.
        off = blocks.centres @ gs.T - np.sin(ds)  # (blocks, frames)
        unsure = np.abs(off) <= (blocks.radius * (1.0 + 1e-6) + 1e-12)[:, None]
        ground = blocks.sizes @ ((off > 0.0) & ~unsure)
        for j in range(len(gs)):
            # The short border blocks' padding rays are NaN: never ground.
            rays = blocks.rays[unsure[:, j]].reshape(-1, 3)
            ground[j] += np.count_nonzero(ground_masks_of_rays(rays, gs[j][None], ds[j : j + 1]))
        out[f0 : f0 + len(gs)] = 1.0 - ground / n
    return out


@dataclass(frozen=True)
class _Blocks:
    rays: np.ndarray  # (B, S, 3) pixel rays block by block, NaN where a border block is short
    sizes: np.ndarray  # (B,) pixels in each block
    centres: np.ndarray  # (B, 3) unit mean ray of each block
    radius: np.ndarray  # (B,) largest |ray - centre| in the block


_BLOCK_PX = 8


@functools.lru_cache(maxsize=2)  # a copy of the pixel rays: about 30 MB at 1280 x 960
def _pixel_blocks(camera: Camera) -> _Blocks:
    rays = camera.pixel_rays()
    h, w = rays.shape[:2]
    bh, bw = -(-h // _BLOCK_PX), -(-w // _BLOCK_PX)
    padded = np.full((bh * _BLOCK_PX, bw * _BLOCK_PX, 3), np.nan)
    padded[:h, :w] = rays
    blocks = padded.reshape(bh, _BLOCK_PX, bw, _BLOCK_PX, 3).swapaxes(1, 2).reshape(bh * bw, -1, 3)
    valid = ~np.isnan(blocks[..., 0])
    centres = np.nansum(blocks, axis=1)
    centres /= np.linalg.norm(centres, axis=-1, keepdims=True)
    radius = np.nanmax(np.linalg.norm(blocks - centres[:, None], axis=-1), axis=1)
    cached = _Blocks(np.ascontiguousarray(blocks), valid.sum(1), centres, radius)
    for a in (cached.rays, cached.sizes, cached.centres, cached.radius):
        a.flags.writeable = False  # shared by every later call for this camera
    return cached


def below_horizon(camera: Camera, g_cam: np.ndarray, dip_rad: float = 0.0) -> np.ndarray:
    """Per pixel centre (height, width), the angle (rad) of its ray below the horizon's cone:
    positive on the ground, by the same cone as :func:`ground_mask_of_rays`. For shading; which
    pixel is ground is :func:`ground_mask_of_rays`'s to say."""
    rays = camera.pixel_rays()
    return np.arcsin(np.clip(rays @ np.asarray(g_cam, float), -1.0, 1.0)) - dip_rad


def sky_mask(camera: Camera, g_cam: np.ndarray, dip_rad: float = 0.0) -> np.ndarray:
    """The true sky mask (height, width) uint8, 255 = sky, 0 = ground, from pixel-centre rays."""
    ground = ground_mask_of_rays(camera.pixel_rays(), g_cam, dip_rad)
    return np.where(ground, 0, 255).astype(np.uint8)
