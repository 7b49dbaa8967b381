"""The visible skyline of a sky mask, beside the geometric horizon (the attitude's truth).

A mask is sky (True, or 255) where a ray hit nothing and ground (False, or 0) elsewhere; any
other value (such as another aircraft, labelled neither) is no side. The skyline is cut between
every pair of 4-neighbour pixels of which one is sky and the other ground, at the midpoint of
their centres (within half a pixel of a straight boundary). From those points:

- ``line``: the total-least-squares line (``scenes.lines.fit_line_tls``) through the points
  undistorted to normalized coordinates, its normal towards the ground (``scenes.lines``);
- per point, its signed distance in pixels of the stored image to the geometric horizon curve
  (``scenes.horizon.true_horizon``), positive where the point lies on the sky side, i.e. where
  the skyline stands above the horizon (a ridge); negative where sky shows below it;
- ``above_px`` (the height 5 % of the skyline's points exceed), ``median_px`` and ``below_px``
  (the depth 5 % of them dip below the horizon, positive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import ground_mask_of_rays, true_horizon
from horizon_bench.scenes.lines import HorizonLine, fit_line_tls
from scipy.spatial import cKDTree

CURVE_SPACING_PX = 0.5  # vertices of the true curve; distances are to its segments
NEAREST_SEGMENTS = 4  # segments (by midpoint) among which a point's nearest is found
MIN_POINTS = 8
SKYLINE_QUANTILE = 95.0  # above_px / below_px: the heights that 5 % of the skyline's points exceed


@dataclass(frozen=True)
class Skyline:
    """The skyline of one mask: its fitted line and how it stands against the geometric horizon (px)."""

    line: HorizonLine | None = None
    above_px: float = math.nan
    median_px: float = math.nan
    below_px: float = math.nan
    points: int = 0


def sky_ground_pairs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel centres (N, 2; u, v) of the sky and of the ground pixel of every 4-neighbour pair
    that the skyline separates, in the same order; ``mask`` (H, W) True/255 sky, False/0 ground."""
    m = np.asarray(mask)
    sky = m == (True if m.dtype == bool else 255)
    ground = m == (False if m.dtype == bool else 0)
    sky_side, ground_side = [], []
    for axis in (0, 1):  # rows (vertical pairs), then columns (horizontal pairs)
        a = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
        b = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
        step = np.array([0.0, 1.0]) if axis == 0 else np.array([1.0, 0.0])
        for first_sky, first_ground, sign in ((sky[a], ground[b], 1.0), (ground[a], sky[b], -1.0)):
            v, u = np.nonzero(first_sky & first_ground)
            p = np.stack([u, v], -1).astype(float)
            q = p + step
            sky_side.append(p if sign > 0 else q)
            ground_side.append(q if sign > 0 else p)
    return np.concatenate(sky_side), np.concatenate(ground_side)


def skyline_points(mask: np.ndarray) -> np.ndarray:
    """The skyline's points (N, 2; u, v in pixels): midpoints between sky and ground pixel centres."""
    s, g = sky_ground_pairs(mask)
    return 0.5 * (s + g)


def fit_skyline(camera: Camera, mask: np.ndarray) -> HorizonLine | None:
    """The TLS line, in undistorted normalized coordinates, through the skyline of ``mask``,
    its normal towards the ground; None with fewer than ``MIN_POINTS`` points."""
    s, g = sky_ground_pairs(mask)
    if len(s) < MIN_POINTS:
        return None
    xy = np.stack(camera.pixel_to_undistorted(*(0.5 * (s + g)).T), -1)
    ground_dir = np.stack(camera.pixel_to_undistorted(*g.T), -1) - np.stack(camera.pixel_to_undistorted(*s.T), -1)
    return fit_line_tls(xy, xy.mean(axis=0) + ground_dir.mean(axis=0))


def _distance_to_polylines(points: np.ndarray, pieces: list[np.ndarray]) -> np.ndarray:
    """Exact distance of points (N, 2) to the nearest segment of the polylines: the segments
    nearest by their midpoints (a k-d tree), then point-to-segment distances."""
    a = np.concatenate([p[:-1] for p in pieces if len(p) >= 2])
    b = np.concatenate([p[1:] for p in pieces if len(p) >= 2])
    k = min(NEAREST_SEGMENTS, len(a))
    _, idx = cKDTree(0.5 * (a + b)).query(points, k=k)
    idx = np.asarray(idx).reshape(len(points), k)
    sa, sb = a[idx], b[idx]
    ab = sb - sa
    length2 = np.maximum(np.einsum("nkj,nkj->nk", ab, ab), 1e-300)
    t = np.clip(np.einsum("nkj,nkj->nk", points[:, None] - sa, ab) / length2, 0.0, 1.0)
    return np.linalg.norm(points[:, None] - (sa + t[..., None] * ab), axis=-1).min(axis=1)


def heights_px(camera: Camera, g_cam: np.ndarray, dip_rad: float, points_px: np.ndarray) -> np.ndarray:
    """Signed distance (px) of image points (N, 2) to the geometric horizon curve: positive on
    its sky side (above it); NaN everywhere when the horizon is not in the image."""
    pts = np.asarray(points_px, float).reshape(-1, 2)
    truth = true_horizon(camera, g_cam, dip_rad, spacing_px=CURVE_SPACING_PX)
    curve = [p for p in truth.polyline_px if len(p) >= 2]
    if not curve or not len(pts):
        return np.full(len(pts), math.nan)
    dist = _distance_to_polylines(pts, curve)
    ground = ground_mask_of_rays(camera.unproject(pts[:, 0], pts[:, 1]), g_cam, dip_rad)
    return np.where(ground, -dist, dist)


def measure_skyline(camera: Camera, mask: np.ndarray, g_cam: np.ndarray, dip_rad: float = 0.0) -> Skyline:
    """The skyline of ``mask`` (H, W) of a camera that sees world down as ``g_cam``, against the
    geometric horizon of dip ``dip_rad`` (radians; 0 on a flat earth)."""
    pts = skyline_points(mask)
    if len(pts) < MIN_POINTS:
        return Skyline(points=len(pts))
    h = heights_px(camera, g_cam, dip_rad, pts)
    line = fit_skyline(camera, mask)
    if not np.isfinite(h).any():
        return Skyline(line, points=len(pts))
    # Quantiles, not the extremes: a mask's boundary lies up to a pixel either side of a smooth
    # curve by quantization alone (measured: 0.98 px on a relief-free sea), while a ridge or a cloud
    # bank spans many columns.
    lo, hi = np.nanpercentile(h, [100.0 - SKYLINE_QUANTILE, SKYLINE_QUANTILE])
    return Skyline(line, float(hi), float(np.nanmedian(h)), float(max(0.0, -lo)), len(pts))
