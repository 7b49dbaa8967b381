"""Compiled inner loops (numba). Each mirrors a plain reference implementation that tests compare it to."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def search_kernel(
    img, fx, fy, cx, cy, k1, k2, distort,
    center_u, center_v, n_u, n_v,
    offsets, angles, shift_steps, step, gap_steps, min_pairs,
    box_u0, box_u1, box_v0, box_v1,
):  # fmt: skip
    """Gradient-sampling search on a raw image (any numeric dtype); returns
    (rotation index, shift index, best score in the image's units).

    Every sample point is on a grid ``rotated base point + j * step * n_rot``; a candidate at
    shift index q reads its sky point at grid index q and its ground point at q + 2 * gap_steps,
    so each grid point is distorted and read once. Base points whose whole grid lies outside
    ``box`` (the image's extent in ideal pixels) are skipped: none of their points can be inside.
    """
    h, w = img.shape
    n_shift = 2 * shift_steps + 1
    n_grid = n_shift + 2 * gap_steps
    first = -(shift_steps + gap_steps)
    ifx = 1.0 / fx
    ify = 1.0 / fy
    vals = np.empty(n_grid)
    pu = np.empty(n_grid)
    pv = np.empty(n_grid)
    ok = np.empty(n_grid, dtype=np.bool_)
    sums = np.empty(n_shift)
    counts = np.empty(n_shift, dtype=np.int64)
    d_u, d_v = n_v, -n_u
    t0 = first * step
    t1 = (first + n_grid - 1) * step
    best_r, best_k, best = -1, -1, -np.inf
    for r in range(angles.shape[0]):
        c = math.cos(angles[r])
        s = math.sin(angles[r])
        nr_u = c * n_u - s * n_v
        nr_v = s * n_u + c * n_v
        dr_u = c * d_u - s * d_v
        dr_v = s * d_u + c * d_v
        sums[:] = 0.0
        counts[:] = 0
        for i in range(offsets.shape[0]):
            bu = center_u + offsets[i] * dr_u
            bv = center_v + offsets[i] * dr_v
            a_u, b_u = bu + t0 * nr_u, bu + t1 * nr_u
            a_v, b_v = bv + t0 * nr_v, bv + t1 * nr_v
            if (a_u < box_u0 and b_u < box_u0) or (a_u > box_u1 and b_u > box_u1):
                continue
            if (a_v < box_v0 and b_v < box_v0) or (a_v > box_v1 and b_v > box_v1):
                continue
            # Positions first, in a loop the compiler can vectorize; then the reads.
            for j in range(n_grid):
                t = (first + j) * step
                pu[j] = bu + t * nr_u
                pv[j] = bv + t * nr_v
            if distort:
                for j in range(n_grid):
                    x = (pu[j] - cx) * ifx
                    y = (pv[j] - cy) * ify
                    r2 = x * x + y * y
                    f = 1.0 + r2 * (k1 + k2 * r2)
                    pu[j] = x * f * fx + cx
                    pv[j] = y * f * fy + cy
            for j in range(n_grid):
                iu = math.floor(pu[j] + 0.5)
                iv = math.floor(pv[j] + 0.5)
                inside = iu >= 0 and iu < w and iv >= 0 and iv < h
                ok[j] = inside
                vals[j] = img[int(iv), int(iu)] if inside else 0.0
            for q in range(n_shift):
                a = q
                b = q + 2 * gap_steps
                if ok[a] and ok[b]:
                    sums[q] += vals[a] - vals[b]
                    counts[q] += 1
        for q in range(n_shift):
            if counts[q] >= min_pairs:
                score = sums[q] / counts[q]
                if score > best:
                    best = score
                    best_r = r
                    best_k = q
    return best_r, best_k, best


@njit(cache=True, nogil=True)
def line_inside_limits(x0, y0, dx, dy, half, n, fx, fy, cx, cy, k1, k2, w, h):
    """First and last t in ``[-half, half]`` (n samples) where ``(x0, y0) + t (dx, dy)``, an
    undistorted normalized line, images inside a w x h frame; (nan, nan) when nowhere."""
    lo = np.nan
    hi = np.nan
    for i in range(n):
        t = -half + 2.0 * half * i / (n - 1)
        x = x0 + t * dx
        y = y0 + t * dy
        r2 = x * x + y * y
        f = 1.0 + r2 * (k1 + k2 * r2)
        u = x * f * fx + cx
        v = y * f * fy + cy
        if u >= -0.5 and u <= w - 0.5 and v >= -0.5 and v <= h - 0.5:
            if lo != lo:
                lo = t
            hi = t
    return lo, hi
