"""Compiled loops of the harness (numba), each with a plain numpy twin in the tests."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def mask_mismatch_truth(rays, det, valid, truth_ground):
    """Per frame: the share of grid rays whose sky/ground class differs between a detected line
    and the truth. ``rays`` (N, 3) unit camera rays; ``det`` (F, 3) nx, ny, d; ``truth_ground``
    (F, N) the true classes (from the masks, or ``scenes.horizon.ground_masks_of_rays``, the one
    ground test). NaN where ``valid`` is false."""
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
