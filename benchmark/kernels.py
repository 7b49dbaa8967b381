"""Compiled loops of the harness (numba), each with a plain numpy twin in the tests."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def mask_mismatch_analytic(rays, det, valid, g, sin_dip):
    """Per frame: the share of grid rays whose sky/ground class differs between a detected line
    and the analytic truth. ``rays`` (N, 3) unit camera rays; ``det`` (F, 3) nx, ny, d;
    ``g`` (F, 3) world down in the camera; ``sin_dip`` (F,). NaN where ``valid`` is false."""
    f_count = det.shape[0]
    out = np.empty(f_count)
    n = rays.shape[0]
    for f in range(f_count):
        if not valid[f]:
            out[f] = np.nan
            continue
        nx, ny, d = det[f, 0], det[f, 1], det[f, 2]
        gx, gy, gz, s = g[f, 0], g[f, 1], g[f, 2], sin_dip[f]
        bad = 0
        for i in range(n):
            rx, ry, rz = rays[i, 0], rays[i, 1], rays[i, 2]
            ground_true = gx * rx + gy * ry + gz * rz > s
            ground_det = nx * rx + ny * ry > d * rz
            if ground_true != ground_det:
                bad += 1
        out[f] = bad / n
    return out


@njit(cache=True, nogil=True)
def mask_mismatch_truth(rays, det, valid, truth_ground):
    """As :func:`mask_mismatch_analytic`, against given truth classes ``truth_ground`` (F, N)."""
    f_count = det.shape[0]
    out = np.empty(f_count)
    n = rays.shape[0]
    for f in range(f_count):
        if not valid[f]:
            out[f] = np.nan
            continue
        nx, ny, d = det[f, 0], det[f, 1], det[f, 2]
        bad = 0
        for i in range(n):
            ground_det = nx * rays[i, 0] + ny * rays[i, 1] > d * rays[i, 2]
            if ground_det != truth_ground[f, i]:
                bad += 1
        out[f] = bad / n
    return out
