"""The k1/k2 radial distortion model, its exact inverse and the check that it does not fold.

In normalized coordinates ``x_d = x (1 + k1 r^2 + k2 r^4)`` with ``r^2 = x^2 + y^2`` (the paper's
model; OpenCV's with k3 = p1 = p2 = 0). The radial map ``D(r) = r (1 + k1 r^2 + k2 r^4)`` is
one-to-one only while ``D'(r) = 1 + 3 k1 r^2 + 5 k2 r^4 > 0``.
"""

from __future__ import annotations

import math

import numpy as np
from horizon_bench.core.errors import DistortionFoldError

# The map must stay one-to-one this far beyond the image's corner radius.
FOLD_MARGIN = 0.05
NEWTON_TOL = 1e-14
NEWTON_MAX_ITER = 80


def distortion_factor(r2: np.ndarray | float, k1: float, k2: float) -> np.ndarray:
    """``1 + k1 r^2 + k2 r^4`` for squared undistorted radius ``r2``."""
    r2 = np.asarray(r2, dtype=float)
    return 1.0 + r2 * (k1 + k2 * r2)


def distorted_radius(r: np.ndarray | float, k1: float, k2: float) -> np.ndarray:
    """``D(r)``: distorted radius for undistorted radius ``r`` (normalized units)."""
    r = np.asarray(r, dtype=float)
    return r * distortion_factor(r * r, k1, k2)


def radial_slope(r: np.ndarray | float, k1: float, k2: float) -> np.ndarray:
    """``D'(r) = 1 + 3 k1 r^2 + 5 k2 r^4``."""
    r2 = np.asarray(r, dtype=float) ** 2
    return 1.0 + r2 * (3.0 * k1 + 5.0 * k2 * r2)


def fold_radius(k1: float, k2: float) -> float:
    """Smallest undistorted radius where ``D'(r) = 0``; ``inf`` if the map never folds."""
    # D'(r) = 1 + 3 k1 s + 5 k2 s^2 with s = r^2 > 0; the stable quadratic formula keeps a
    # tiny k2 from overflowing.
    a, b, c = 5.0 * k2, 3.0 * k1, 1.0
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return math.inf
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    roots = [c / q] if q != 0.0 else []
    if a != 0.0:
        roots.append(q / a)
    positive = [s for s in roots if math.isfinite(s) and s > 0.0]
    return math.sqrt(min(positive)) if positive else math.inf


def max_distorted_radius(k1: float, k2: float) -> float:
    """Largest distorted radius reachable before the fold (``inf`` without a fold)."""
    rf = fold_radius(k1, k2)
    if not math.isfinite(rf):
        return math.inf
    with np.errstate(over="ignore"):  # a fold at an astronomic radius: reach is infinite
        reach = float(distorted_radius(rf, k1, k2))
    return reach if math.isfinite(reach) else math.inf


def check_invertible(k1: float, k2: float, corner_radius: float, margin: float = FOLD_MARGIN) -> None:
    """Raise :class:`DistortionFoldError` unless ``D`` is one-to-one up to the image corner.

    ``corner_radius`` is the largest distorted normalized radius inside the image; the map must
    stay monotonic up to ``(1 + margin)`` times that.
    """
    limit = (1.0 + margin) * corner_radius
    reach = max_distorted_radius(k1, k2)
    if reach < limit:
        rf = fold_radius(k1, k2)
        raise DistortionFoldError(
            "distortion (k1, k2)",
            (k1, k2),
            f"the lens model folds at undistorted radius {rf:.4f} (distorted radius {reach:.4f}),"
            f" inside the image's corner radius {corner_radius:.4f} plus a {margin:.0%} margin;"
            " choose k1/k2 with 1 + 3 k1 r^2 + 5 k2 r^4 > 0 over the whole image",
        )


def distort(x: np.ndarray, y: np.ndarray, k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    """Undistorted normalized (x, y) to distorted normalized coordinates."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    f = distortion_factor(x * x + y * y, k1, k2)
    return x * f, y * f


def undistort_radius(r_d: np.ndarray | float, k1: float, k2: float) -> np.ndarray:
    """Exact inverse of ``D`` on its monotonic branch: Newton in r, safeguarded by bisection.

    Radii beyond the fold (unreachable) give NaN. Converges to about 1e-14 in r.
    """
    r_d = np.asarray(r_d, dtype=float)
    out_shape = r_d.shape
    r_d = r_d.ravel()
    rf = fold_radius(k1, k2)
    reach = max_distorted_radius(k1, k2)
    lo = np.zeros_like(r_d)
    if math.isfinite(rf):
        hi = np.full_like(r_d, rf)
    else:
        # Without a fold D grows without bound: double an upper bracket until D(hi) >= r_d.
        hi = np.maximum(r_d, 1e-300)
        for _ in range(200):
            short = distorted_radius(hi, k1, k2) < r_d
            if not short.any():
                break
            hi = np.where(short, hi * 2.0, hi)
    r = np.clip(r_d, lo, hi)
    for _ in range(NEWTON_MAX_ITER):
        f = distorted_radius(r, k1, k2) - r_d
        lo = np.where(f < 0.0, r, lo)
        hi = np.where(f > 0.0, r, hi)
        slope = radial_slope(r, k1, k2)
        with np.errstate(divide="ignore", invalid="ignore"):
            r_new = r - f / slope
        outside = ~np.isfinite(r_new) | (r_new < lo) | (r_new > hi)
        r_new = np.where(outside, 0.5 * (lo + hi), r_new)
        step = np.abs(r_new - r)
        r = r_new
        if float(np.max(step, initial=0.0)) <= NEWTON_TOL:
            break
    r = np.where((r_d < 0.0) | (r_d > reach) | ~np.isfinite(r_d), np.nan, r)
    return r.reshape(out_shape)


def undistort(x_d: np.ndarray, y_d: np.ndarray, k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    """Distorted normalized (x_d, y_d) to undistorted normalized coordinates (NaN past the fold)."""
    x_d = np.asarray(x_d, dtype=float)
    y_d = np.asarray(y_d, dtype=float)
    if k1 == 0.0 and k2 == 0.0:
        return x_d.copy(), y_d.copy()
    r_d = np.hypot(x_d, y_d)
    r = undistort_radius(r_d, k1, k2)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(r_d > 0.0, r / r_d, 1.0)
    return x_d * scale, y_d * scale
