"""The compiled mask kernels of the harness against plain-python loops written here."""

import math

import numpy as np
import pytest
from horizon_bench.benchmark.kernels import mask_mismatch_truth
from horizon_bench.scenes.horizon import ground_masks_of_rays


def _reference_share(rays, line, ground_true) -> float:
    """Share of rays whose class differs: a ray (x, y, z) is ground for the line
    ``nx X + ny Y = d`` in normalized coordinates X = x / z, Y = y / z when nx x + ny y > d z."""
    nx, ny, d = line
    bad = 0
    for (x, y, z), truth in zip(rays.tolist(), ground_true, strict=True):
        if (nx * x + ny * y > d * z) != truth:
            bad += 1
    return bad / len(rays)


def _case(seed: int, frames: int = 7, n: int = 500):
    gen = np.random.default_rng(seed)
    rays = gen.normal(size=(n, 3))
    rays[:, 2] = np.abs(rays[:, 2]) + 0.5  # in front of the camera
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    roll = gen.uniform(-math.pi, math.pi, frames)
    det = np.stack([np.sin(roll), np.cos(roll), gen.uniform(-0.5, 0.5, frames)], -1)
    g = gen.normal(size=(frames, 3))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    sin_dip = np.sin(np.radians(gen.uniform(0.0, 2.0, frames)))
    valid = np.ones(frames, dtype=np.bool_)
    valid[2::5] = False
    return np.ascontiguousarray(rays), np.ascontiguousarray(det), valid, np.ascontiguousarray(g), sin_dip


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mask_mismatch_against_the_analytic_ground_counts_like_a_plain_loop(seed):
    rays, det, valid, g, sin_dip = _case(seed)
    got = mask_mismatch_truth(rays, det, valid, ground_masks_of_rays(rays, g, np.arcsin(sin_dip)))
    for f in range(len(det)):
        if not valid[f]:
            assert math.isnan(got[f])
            continue
        # Truth: a ray hits the ground when it points below the horizontal by more than the dip.
        truth = [sum(a * b for a, b in zip(r, g[f].tolist(), strict=True)) > sin_dip[f] for r in rays.tolist()]
        assert got[f] == _reference_share(rays, det[f], truth)


@pytest.mark.parametrize("seed", [3, 4])
def test_mask_mismatch_truth_counts_like_a_plain_loop(seed):
    rays, det, valid, _, _ = _case(seed)
    truth = np.random.default_rng(seed + 100).random((len(det), len(rays))) < 0.4
    got = mask_mismatch_truth(rays, det, valid, truth)
    for f in range(len(det)):
        if not valid[f]:
            assert math.isnan(got[f])
            continue
        assert got[f] == _reference_share(rays, det[f], truth[f].tolist())


def test_a_line_equal_to_the_truth_mismatches_nowhere_and_its_flip_everywhere():
    # Hand case: flat earth (no dip), the detected line is the true one g_x X + g_y Y + g_z = 0.
    rays, _, _, g, _ = _case(5, frames=1)
    gx, gy, gz = g[0]
    norm = math.hypot(gx, gy)
    line = np.array([[gx / norm, gy / norm, -gz / norm], [-gx / norm, -gy / norm, gz / norm]])
    truth = ground_masks_of_rays(rays, np.repeat(g, 2, 0), np.zeros(2))
    got = mask_mismatch_truth(rays, line, np.ones(2, np.bool_), truth)
    assert got.tolist() == [0.0, 1.0]
