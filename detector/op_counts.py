"""Operations per frame of a detector's datapath, from its parameters and the camera: the paper's
gradient-sampling search (``detector.kernels.search_kernel``) and ``robust``
(``detector.region_kernels`` and the array code of ``detector.robust``).

The counts are those of a fixed schedule, as a pipeline runs it: every loop at its full trip
count. The CPU kernels' data-dependent exits are not taken (base points whose grid lies outside the
image's box, one-region splits, profiles that leave the image, a frame ``robust`` calls "no
horizon", which skips the refinement), so on a real frame the CPU does at most this much.

Each loop's cost per iteration is its arithmetic as the code writes it, counted per category:

- ``reads``: pixel reads from the frame (one per ``img[v, u]``; a bilinear sample is four);
- ``mults``: multiplications; ``adds``: additions, subtractions and negations (a multiply-accumulate
  is one of each); ``divs``: divisions by a value of the frame (a count, a determinant);
  ``const_divs``: divisions by a parameter or a camera constant, which the code writes as
  divisions and a pipeline does as a product with a reciprocal; ``logs``, ``exps``: logarithms
  and exponentials (a LUT in hardware); ``trig``: sine, cosine, arc tangent (once per angle: a
  ROM); ``comps``: comparisons, ``min``, ``max``, ``abs`` and each bound of a clamp;
- ``memory_words``: the on-chip words the datapath keeps while it runs (accumulator bins, the
  candidates' scores, sample buffers), summed over the stages (each stage has its own).

Products of a loop index with a constant (``t = j * step``), integer index arithmetic and loop
control come from counters and ROMs in hardware and are not counted; ``floor`` and ``int`` are
truncations, not counted either. ``tests/detector/test_op_counts.py`` checks the trip counts
against the kernels' own Python code run under a line tracer, and the per-iteration costs of the
region solve against an operator count of its source.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from horizon_bench.detector.gradient_sampling import GradientSamplingParams
from horizon_bench.detector.robust import RobustParams, cell_grid, profile_half_px, search_angles
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.lines import HorizonLine

CATEGORIES = ("reads", "mults", "adds", "divs", "const_divs", "logs", "exps", "trig", "comps")


@dataclass(frozen=True)
class Ops:
    """Operation counts (see the module's docstring for what each counts)."""

    reads: int = 0
    mults: int = 0
    adds: int = 0
    divs: int = 0
    const_divs: int = 0
    logs: int = 0
    exps: int = 0
    trig: int = 0
    comps: int = 0
    memory_words: int = 0

    def __add__(self, other: Ops) -> Ops:
        return Ops(*(a + b for a, b in zip(dataclasses.astuple(self), dataclasses.astuple(other), strict=True)))

    def times(self, n: int) -> Ops:
        """These operations repeated ``n`` times (the memory is the same words, reused)."""
        return Ops(**{c: getattr(self, c) * n for c in CATEGORIES}, memory_words=self.memory_words)

    @property
    def arithmetic(self) -> int:
        """Every arithmetic operation (all but the reads and the memory)."""
        return sum(getattr(self, c) for c in CATEGORIES[1:])

    def to_dict(self) -> dict[str, int]:
        return {**dataclasses.asdict(self), "arithmetic": self.arithmetic}


@dataclass(frozen=True)
class DatapathCount:
    """A detector's operations per frame: by stage, their total, and the loop trip counts behind them."""

    detector: str
    stages: dict[str, Ops]
    trips: dict[str, int]

    @property
    def total(self) -> Ops:
        out = Ops()
        for ops in self.stages.values():
            out = out + ops
        return out

    def to_dict(self) -> dict:
        return {"detector": self.detector, "total": self.total.to_dict(), "trips": dict(self.trips),
                "stages": {k: v.to_dict() for k, v in self.stages.items()}}  # fmt: skip


# The undistorted-to-distorted pixel map as both kernels write it: x = (pu - cx) * ifx, y likewise,
# r2 = x x + y y, f = 1 + r2 (k1 + k2 r2), pu = x f fx + cx, pv likewise.
DISTORT = Ops(mults=10, adds=7)


def gradient_sampling_ops(params: GradientSamplingParams, camera: Camera) -> DatapathCount:
    """The paper's search per frame (``search_kernel``): every rotation, every base point, every grid
    point distorted (when ``params.distortion`` or, left None, when the camera has distortion) and
    read once; each candidate's pairs summed and its mean compared."""
    distort = camera.has_distortion if params.distortion is None else bool(params.distortion)
    n_rot = 2 * math.floor(params.deg_range / params.deg_step + 1e-9) + 1
    n_shift = 2 * params.shift_steps + 1
    n_grid = n_shift + 2 * params.gap_steps
    bases = n_rot * params.samples
    points = bases * n_grid
    # Per rotation: cos, sin; the rotated normal and direction (four 2-term sums).
    rotation = Ops(trig=2, mults=8, adds=4)
    # Per base point: bu, bv (a MAC each); the grid's two ends in u and v (four MACs); the box test.
    base = Ops(mults=6, adds=6, comps=8)
    # Per grid point: pu, pv (a MAC each), the distortion, rounding (two adds), the inside test, the read.
    point = Ops(mults=2, adds=4, comps=4, reads=1) + (DISTORT if distort else Ops())
    # Per candidate and base point: both-inside test, sum += sky - ground, count += 1.
    pair = Ops(adds=3)
    # Per candidate: the pair-count test, the mean, the running best.
    candidate = Ops(comps=2, divs=1)
    stages = {
        "rotations": rotation.times(n_rot),
        "base_points": base.times(bases),
        "sample_points": dataclasses.replace(point.times(points), memory_words=2 * n_grid),
        "candidates": dataclasses.replace(
            pair.times(bases * n_shift) + candidate.times(n_rot * n_shift), memory_words=2 * n_shift
        ),
    }
    trips = {"rotations": n_rot, "base_points": bases, "grid_points": points, "pairs": bases * n_shift,
             "candidates": n_rot * n_shift}  # fmt: skip
    return DatapathCount("gradient-sampling", stages, trips)


def region_log_var_ops(plane: bool) -> Ops:
    """One region's ``_region_log_var``: the ridge, the adjugate of the 3 x 3 normal equations and
    its determinant, the mean's residual, with ``plane`` the threshold test, the three
    coefficients and the plane's residual, then the two floored log-variances."""
    # sxx, syy (ridge * n + acc); six cofactors (two products and a difference each); det (3 MACs);
    # mean = sf / n; rss = sff - sf * mean; tm = acc10 / n; log(max(rss / n, floor));
    # log(max(acc11 / n - tm * tm, floor)); their sum.
    ops = Ops(mults=2 + 12 + 3 + 1 + 1, adds=2 + 6 + 2 + 1 + 1 + 1, divs=1 + 1 + 1 + 1, comps=2, logs=2)
    if plane:
        # det > 1e-12 n n n; b0, b1, b2 (three products, two adds and a division each);
        # rss = min(rss, sff - (b0 sf + b1 sxf + b2 syf)).
        ops = ops + Ops(mults=3 + 9 + 3, adds=6 + 3, divs=3, comps=1 + 1)
    return ops


# One cell's twelve sums (``_cell_sums``): x x, x y, y y, f f, x f, y f, t t.
CELL_SUMS = Ops(mults=7)


def robust_sizes(params: RobustParams, camera: Camera) -> dict[str, int]:
    """The loop sizes of ``robust`` on ``camera``, as ``Robust.detect`` derives them with a prior:
    cells, the reads per cell, angles, split bins, edge points, profile samples and steps."""
    grid = cell_grid(camera, params.cells)
    angles = len(search_angles(params, HorizonLine(0.0, 1.0, 0.0)))  # any prior: the count is the same
    n_s = 2 * profile_half_px(params, camera)[1] + 1
    return {"cells": len(grid.us), "reads_per_cell": (2 * grid.half + 1) ** 2, "angles": angles,
            "bins": grid.n_bins, "edges": params.edges, "profile": n_s, "steps": n_s - 2 * params.side_px + 1,
            "side_px": params.side_px, "tukey_iterations": 4}  # fmt: skip


def robust_ops(params: RobustParams, camera: Camera) -> DatapathCount:
    """``robust`` per frame: cell features, every angle's binning and every split's two region
    solves, the posterior over the candidates, the edge profiles and the Tukey fit."""
    z = robust_sizes(params, camera)
    c, m, t, b, e = z["cells"], z["reads_per_cell"], z["angles"], z["bins"], z["edges"]
    n_s, steps, side = z["profile"], z["steps"], z["side_px"]
    splits = t * (b + 1)
    # cell_features per cell: m reads, their sum, the mean, m |read - mean|, mean / scale and
    # dev / n / scale; the clamps of the m column and sqrt(m) row indices (two bounds each).
    cell = Ops(reads=m, adds=2 * m, const_divs=4, comps=m + 2 * m + 2 * math.isqrt(m))
    # split_scores: every cell's sums once (kept, 12 words a cell) and the one-region solve, the
    # reciprocal of d_step; per angle sin, cos; per cell and angle the bin (two MACs, a product by
    # the reciprocal, a clamp) and twelve adds of the kept sums.
    whole = (CELL_SUMS + Ops(adds=12)).times(c) + region_log_var_ops(params.sky_plane) + Ops(const_divs=1)
    angle = Ops(trig=2)
    binning = Ops(mults=3, adds=2, comps=2) + Ops(adds=12)
    # Per split: ng = n - ns, the two size tests, ground = tot - sky (12), the two solves, the score
    # -0.5 (ns lv_s + ng lv_g) and the contrast sky_f / ns - ground_f / ng; between splits sky += bin.
    grow = Ops(adds=12)
    split = (Ops(adds=1 + 12 + 1 + 1, comps=2, mults=3, divs=2)
             + region_log_var_ops(params.sky_plane) + region_log_var_ops(params.ground_plane))  # fmt: skip
    # Robust.detect on the (angles, bins + 1) candidates: ll / temper, the separable prior (two adds
    # and its constant), the split mask, the argmax, p_view's prior (ll / temper again, a
    # difference) and three log-sum-exps over the grid (the splits; p_view's two sets, which
    # partition it; the mass near the best): a max, a difference, an exp and a sum each.
    candidate = Ops(const_divs=2, adds=3 + 1 + 3 * 2, comps=1 + 1 + 3, exps=3)
    # Per angle and per bin: the prior's difference, division, square and half; the near mask's
    # |difference| against its reach; per bin the search's reach |d - d0| against its limit.
    axis = Ops(adds=1, const_divs=1, mults=2) + Ops(adds=1, comps=2)
    prior_axes = axis.times(t + b + 1) + Ops(adds=1, comps=2).times(b + 1)
    # edge_profiles per sample: base + t n (two MACs), the distortion, the four bounds, the two
    # clamps, the fractions, the bilinear sample (four reads, eight products, seven adds).
    sample = Ops(mults=2 + 8, adds=2 + 2 + 7, comps=4 + 2, reads=4) + (DISTORT if camera.has_distortion else Ops())
    # Per step position: 2 side_px sums, the step sign (before - after) / side_px, the running best;
    # the scan for the first strong step (a product and three comparisons per position), the parabola.
    step = Ops(adds=2 * side + 1, mults=1, const_divs=1, comps=1)
    scan = Ops(mults=1, comps=3)
    peak = Ops(mults=2, adds=2 + 1 + 3, divs=1, comps=1 + 2 + 1 + 2)
    # _refine per edge: the base point, the edge point base + pos n, the residual and the agree test,
    # the finite-and-strong test.
    per_edge = Ops(mults=2 + 2 + 2, adds=2 + 2 + 3, comps=2 + 2)
    # fit_line_tukey per iteration and point: three weighted sums (two products, three adds), the
    # scatter (two differences, six products, three adds), the residual (two differences, two
    # products, an add, an abs), the median (log2 m comparisons a point), the weight (a division, a
    # comparison, three products, a difference); per iteration the centroid, the angle and normal.
    lg = max(1, math.ceil(math.log2(e)))
    tukey_point = Ops(mults=2 + 6 + 2 + 3, adds=3 + 5 + 3 + 1, divs=1, comps=1 + lg + 1)
    tukey_iter = Ops(divs=2, comps=1 + 1 + 1, trig=3, mults=1 + 1 + 2 + 1 + 1, adds=1 + 1 + 1 + 2)
    it = z["tukey_iterations"]
    # The weights' cap: the steps' median (log2 m comparisons a point), a product, a minimum.
    cap = Ops(mults=1, comps=lg + 1) if params.weight_cap > 0.0 else Ops()
    stages = {
        "cells": dataclasses.replace(cell.times(c), memory_words=2 * c),
        "binning": dataclasses.replace(whole + angle.times(t) + binning.times(c * t), memory_words=12 * (b + 1 + c)),
        "splits": dataclasses.replace(split.times(splits) + grow.times(t * b), memory_words=24 + 2 * splits),
        "posterior": candidate.times(splits) + prior_axes,
        "edges": dataclasses.replace(
            sample.times(e * n_s)
            + step.times(e * steps)
            + scan.times(e * (steps - 2))
            + peak.times(e)
            + per_edge.times(e),
            memory_words=2 * n_s + 2 * e,
        ),
        "tukey": dataclasses.replace(tukey_point.times(e * it) + tukey_iter.times(it) + cap.times(e), memory_words=e),
    }
    trips = {"cells": c, "cell_reads": c * m, "cell_sums": c, "angles": t, "binned": c * t,
             "splits": splits, "region_solves": 2 * splits + 1, "profile_samples": e * n_s, "steps": e * steps,
             "tukey_points": e * it}  # fmt: skip
    return DatapathCount("robust", stages, trips)


def compare_ops(robust: DatapathCount, paper: DatapathCount) -> dict[str, float]:
    """Per category (and ``arithmetic``, ``memory_words``), robust's count over the paper's; NaN where
    the paper's is zero."""
    a, p = robust.total.to_dict(), paper.total.to_dict()
    return {k: (a[k] / p[k] if p[k] else math.nan) for k in a}
