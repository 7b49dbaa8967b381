"""The emulation's per-candidate sums, for comparing the simulated core with it sum by sum.

``fast.run_kernel`` keeps its accumulators to itself; :func:`candidate_sums` repeats its search
loop with the same compiled primitives (``fast.quantize_signal``, ``fast.exact_add``,
``fast.distort_point``) and returns every candidate's accumulated difference and pair count,
and the search's overflow counts per signal.
The tests check that its winner is the one ``FastPath.run`` returns, so the two loops cannot drift
apart unnoticed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from horizon_bench.detector.fpga import fast
from horizon_bench.detector.fpga.fast import ACC, ADDRESS, COORD, DIFF, NORMAL, ROT_TRIG, FastPath
from horizon_bench.detector.fpga.formats import SIGNALS
from horizon_bench.detector.fpga.roms import Roms
from numba import njit


@njit(cache=True, nogil=True)
def _sums(img, F, C, prior, rot_cos, rot_sin, offsets, shifts, acc, cnt, counts):  # pragma: no cover - numba
    fc, fnl, ftr, facc, fdiff = F[COORD, 1], F[NORMAL, 1], F[ROT_TRIG, 1], F[ACC, 1], F[DIFF, 1]
    cu, cv, nu, nv = prior[0], prior[1], prior[2], prior[3]
    h, w = img.shape
    n_grid = shifts.shape[0]
    gap2 = 2 * C[fast.C_GAP]
    inside = np.empty(n_grid, np.bool_)
    vals = np.empty(n_grid, np.int64)
    distort = C[fast.C_DISTORT] != 0
    for r in range(rot_cos.shape[0]):
        nru = fast.quantize_signal(rot_cos[r] * nu - rot_sin[r] * nv, ftr + fnl, F, NORMAL, counts, True)
        nrv = fast.quantize_signal(rot_sin[r] * nu + rot_cos[r] * nv, ftr + fnl, F, NORMAL, counts, True)
        for i in range(offsets.shape[0]):
            s2, f2 = fast.exact_add(cu, fc, offsets[i] * nrv, fc + fnl)
            bu = fast.quantize_signal(s2, f2, F, COORD, counts, True)
            s2, f2 = fast.exact_add(cv, fc, -(offsets[i] * nru), fc + fnl)
            bv = fast.quantize_signal(s2, f2, F, COORD, counts, True)
            for j in range(n_grid):
                s2, f2 = fast.exact_add(bu, fc, shifts[j] * nru, fc + fnl)
                pu = fast.quantize_signal(s2, f2, F, COORD, counts, True)
                s2, f2 = fast.exact_add(bv, fc, shifts[j] * nrv, fc + fnl)
                pv = fast.quantize_signal(s2, f2, F, COORD, counts, True)
                ok = pu >= C[fast.C_BU0] and pu <= C[fast.C_BU1] and pv >= C[fast.C_BV0] and pv <= C[fast.C_BV1]
                inside[j] = False
                vals[j] = 0
                if ok:
                    if distort:
                        pu, pv = fast.distort_point(pu, pv, F, counts, C, True)
                    iu = fast.quantize_signal(pu, fc, F, ADDRESS, counts, True)
                    iv = fast.quantize_signal(pv, fc, F, ADDRESS, counts, True)
                    if iu >= 0 and iu < w and iv >= 0 and iv < h:
                        inside[j] = True
                        vals[j] = np.int64(img[iv, iu])
            for q in range(n_grid - gap2):
                if inside[q] and inside[q + gap2]:
                    dd = fast.quantize_signal(vals[q] - vals[q + gap2], 0, F, DIFF, counts, True)
                    s2, f2 = fast.exact_add(acc[r, q], facc, dd, fdiff)
                    acc[r, q] = fast.quantize_signal(s2, f2, F, ACC, counts, True)
                    cnt[r, q] += 1


@dataclass(frozen=True)
class CandidateSums:
    """Every candidate's sum (acc codes) and pair count, (rotations, candidates), and the winner."""

    acc: np.ndarray
    count: np.ndarray
    best: tuple[int, int, int, int] | None  # rotation, candidate, acc, count; None without a winner
    overflows: dict[str, int]  # the search's overflowing re-quantizations per signal (no pre-calculation)


def best_of(acc: np.ndarray, count: np.ndarray, min_pairs: int) -> tuple[int, int, int, int] | None:
    """The running best of ``fast.run_kernel``: first maximal acc / count, by exact cross-multiplication."""
    best = None
    for r in range(acc.shape[0]):
        for q in range(acc.shape[1]):
            a, n = int(acc[r, q]), int(count[r, q])
            if n >= min_pairs and (best is None or a * best[3] > best[2] * n):
                best = (r, q, a, n)
    return best


def candidate_sums(roms: Roms, img: np.ndarray, prior: tuple[int, int, int, int]) -> CandidateSums:
    """The emulation's sums for a prior (centre u, v in coord codes; normal u, v in normal codes)."""
    fp = FastPath(roms)
    n_cand = roms.shifts.shape[0] - 2 * roms.spec.gap_steps
    acc = np.zeros((roms.rot_cos.shape[0], n_cand), np.int64)
    cnt = np.zeros_like(acc)
    counts = np.zeros(len(SIGNALS), np.int64)
    _sums(np.ascontiguousarray(img), fp.table, fp.consts, np.array(prior, np.int64), roms.rot_cos, roms.rot_sin,
          roms.offsets, roms.shifts, acc, cnt, counts)  # fmt: skip
    ovf = {s: int(counts[i]) for i, s in enumerate(SIGNALS)}
    return CandidateSums(acc, cnt, best_of(acc, cnt, roms.spec.min_pairs), ovf)
