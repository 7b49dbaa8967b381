"""The compiled integer fast path: the datapath of ``apy_model`` on int64 codes, bit for bit.

Every exact intermediate (a product: fraction bits add; a sum: aligned to the finer operand) is
an int64 code with its fraction-bit count; each named signal is re-quantized with
:func:`detector.fpga.fixed.requantize` and its overflows counted. The operations and their order
are those of ``apy_model``; the tests compare both on every test frame.
"""

from __future__ import annotations

import numpy as np
from horizon_bench.detector.fpga.apy_model import FxResult
from horizon_bench.detector.fpga.fixed import (
    format_table,
    from_double,
    requantize,
    rsqrt_exponent,
    seed_index,
    sine_lookup,
)
from horizon_bench.detector.fpga.formats import SIGNAL_INDEX, SIGNALS, Design
from horizon_bench.detector.fpga.roms import Roms
from numba import njit

ANGLE, TRIG_ADDR, EULER_TRIG, BTOC, VEC = (SIGNAL_INDEX[s] for s in ("angle", "trig_addr", "euler_trig", "btoc", "vec"))
NORM_SQ, DIST_SQ, RSQRT, NORMAL, COORD = (SIGNAL_INDEX[s] for s in ("norm_sq", "dist_sq", "rsqrt", "normal", "coord"))
FOCAL, INV_FOCAL, KCOEF, NORM, R2 = (SIGNAL_INDEX[s] for s in ("focal", "inv_focal", "kcoef", "norm", "r2"))
POLY, ADDRESS, ROT_TRIG, DIFF, ACC = (SIGNAL_INDEX[s] for s in ("poly", "address", "rot_trig", "diff", "acc"))

# Scalar ROM words and parameters, packed in one array.
(C_ASPECT, C_TSTEP, C_FX, C_FY, C_IFX, C_IFY, C_K1, C_K2, C_ONE, C_THREE, C_CX, C_CY, C_BU0, C_BU1, C_BV0, C_BV1,
 C_RADIUS_SQ, C_W, C_H, C_CAMDIST, C_DISTORT, C_MIN_PAIRS, C_GAP, C_K, C_M, C_ABITS, C_SEEDBITS, C_NEWTON,
 N_CONSTS) = range(29)  # fmt: skip


def pack_consts(roms: Roms) -> np.ndarray:
    """The scalar ROM words and parameters in the kernel's layout."""
    d, sp, cam = roms.design, roms.spec, roms.camera
    values = [roms.aspect, roms.tstep, *roms.focal, *roms.inv_focal, *roms.kcoef, roms.poly_one, roms.rsqrt_three,
              *roms.principal, *roms.box, roms.radius_sq, cam.width, cam.height, int(roms.camera_distortion),
              int(sp.distort), sp.min_pairs, sp.gap_steps, sp.shift_steps, roms.endpoint_samples,
              d["trig_addr"].word, d.rsqrt_seed_bits, d.newton_steps]  # fmt: skip
    assert len(values) == N_CONSTS
    return np.array(values, dtype=np.int64)


@njit(cache=True, nogil=True)
def quantize_signal(x, f_in, F, sig, counts, active):
    """Round and saturate code ``x`` (``f_in`` fraction bits) to signal ``sig``'s format; count an
    overflow in ``counts[sig]`` when ``active``."""
    code, over = requantize(x, f_in, F[sig, 0], F[sig, 1], F[sig, 2], F[sig, 3], F[sig, 4])
    if over and active:
        counts[sig] += 1
    return code


@njit(cache=True, nogil=True)
def _al(x, f_from, f_to):
    """Align a code to more fraction bits (exact)."""
    return x << (f_to - f_from)


@njit(cache=True, nogil=True)
def exact_add(a, fa, b, fb):
    """Exact sum: (code, fraction bits)."""
    f = max(fa, fb)
    return _al(a, fa, f) + _al(b, fb, f), f


@njit(cache=True, nogil=True)
def _rsqrt(s, fs, F, counts, C, seed):
    """(y, e, s_n): ``s = s_n 4^e`` and 1/sqrt(s) ~ y 2^-e, as in ``apy_model.rsqrt``."""
    fr = F[RSQRT, 1]
    e = rsqrt_exponent(s, fs)
    sn = quantize_signal(s, fs + 2 * e, F, RSQRT, counts, True)
    y = seed[seed_index(sn, fr, C[C_SEEDBITS], seed.shape[0])]
    for _ in range(C[C_NEWTON]):
        t = quantize_signal(sn * y, 2 * fr, F, RSQRT, counts, True)
        t = quantize_signal(t * y, 2 * fr, F, RSQRT, counts, True)
        u = quantize_signal(C[C_THREE] - t, fr, F, RSQRT, counts, True)
        y = quantize_signal(y * u, 2 * fr + 1, F, RSQRT, counts, True)
    return y, e, sn


@njit(cache=True, nogil=True)
def distort_point(pu, pv, F, counts, C, active):
    """An ideal pixel's codes (``pu``, ``pv``) through the k1/k2 distortion, every step in its format."""
    fc, fi, fn, fk, fp, ff = F[COORD, 1], F[INV_FOCAL, 1], F[NORM, 1], F[KCOEF, 1], F[POLY, 1], F[FOCAL, 1]
    fr2 = F[R2, 1]
    x = quantize_signal((pu - C[C_CX]) * C[C_IFX], fc + fi, F, NORM, counts, active)
    y = quantize_signal((pv - C[C_CY]) * C[C_IFY], fc + fi, F, NORM, counts, active)
    r2 = quantize_signal(x * x + y * y, 2 * fn, F, R2, counts, active)
    p = quantize_signal(C[C_K2] * r2, fk + fr2, F, POLY, counts, active)
    s, fs = exact_add(p, fp, C[C_K1], fk)
    p = quantize_signal(s, fs, F, POLY, counts, active)
    p = quantize_signal(p * r2, fp + fr2, F, POLY, counts, active)
    p = quantize_signal(p + C[C_ONE], fp, F, POLY, counts, active)
    xd = quantize_signal(x * p, fn + fp, F, NORM, counts, active)
    yd = quantize_signal(y * p, fn + fp, F, NORM, counts, active)
    s, fs = exact_add(xd * C[C_FX], fn + ff, C[C_CX], fc)
    du = quantize_signal(s, fs, F, COORD, counts, active)
    s, fs = exact_add(yd * C[C_FY], fn + ff, C[C_CY], fc)
    dv = quantize_signal(s, fs, F, COORD, counts, active)
    return du, dv


@njit(cache=True, nogil=True)
def _inside_frame(cu, cv, fc, w, h):
    half = 1 << (fc - 1)
    return cu >= -half and cu <= (2 * w - 1) * half and cv >= -half and cv <= (2 * h - 1) * half


@njit(cache=True, nogil=True)
def _visible_part(fu, fv, nu, nv, off, F, counts, C, seed, out):
    """End-point sampling as ``apy_model.visible_part``; fills out[0:6] = t0, t1, u0, v0, u1, v1."""
    fc, fd, fr, fnl, fb = F[COORD, 1], F[DIST_SQ, 1], F[RSQRT, 1], F[NORMAL, 1], F[BTOC, 1]
    dd, fdd = off * off, 2 * fc
    r2, f2 = C[C_RADIUS_SQ], fd
    f = max(fdd, f2)
    if _al(dd, fdd, f) >= _al(r2, f2, f):
        return False
    s, fs = exact_add(r2, f2, -dd, fdd)
    q = quantize_signal(s, fs, F, DIST_SQ, counts, True)
    if q <= 0:
        return False
    y, e, sn = _rsqrt(q, fd, F, counts, C, seed)
    h = quantize_signal(sn * y, 2 * fr - e, F, COORD, counts, True)
    st = quantize_signal(h * C[C_TSTEP], fc + fb, F, COORD, counts, True)
    first = -1
    for i in range(C[C_M]):
        t = quantize_signal(i * st - h, fc, F, COORD, counts, True)
        s, fs = exact_add(fu, fc, t * nv, fc + fnl)
        pu = quantize_signal(s, fs, F, COORD, counts, True)
        s, fs = exact_add(fv, fc, -(t * nu), fc + fnl)
        pv = quantize_signal(s, fs, F, COORD, counts, True)
        if C[C_CAMDIST]:
            pu, pv = distort_point(pu, pv, F, counts, C, True)
        if _inside_frame(pu, pv, fc, C[C_W], C[C_H]):
            if first < 0:
                first = i
                out[0] = t
                out[2] = pu
                out[3] = pv
            out[1] = t
            out[4] = pu
            out[5] = pv
    return first >= 0


@njit(cache=True, nogil=True)
def run_kernel(img, F, C, angles, counts, euler_sin, btoc, seed, rot_cos, rot_sin, offsets, shifts, out):
    """One frame. ``angles``: pitch and roll codes (angle format); ``out`` (18,): status (0 prior off
    the image, 1 no candidate, 2 valid), rotation, shift, acc, count, prior centre u v, prior normal
    u v, winner point u v, winner normal u v, end points u0 v0 u1 v1, end points found."""
    fa, fe, fb, fv = F[ANGLE, 1], F[EULER_TRIG, 1], F[BTOC, 1], F[VEC, 1]
    fns, fr, fnl, fc, ff = F[NORM_SQ, 1], F[RSQRT, 1], F[NORMAL, 1], F[COORD, 1], F[FOCAL, 1]
    ftr, facc, fdiff = F[ROT_TRIG, 1], F[ACC, 1], F[DIFF, 1]
    out[:] = 0
    a_bits = C[C_ABITS]
    quarter = 1 << (a_bits - 2)
    sn = np.empty(2, np.int64)
    cs = np.empty(2, np.int64)
    for k in range(2):
        addr = quantize_signal(angles[k], fa, F, TRIG_ADDR, counts, True)
        sn[k] = sine_lookup(addr, euler_sin, a_bits)
        cs[k] = sine_lookup(addr + quarter, euler_sin, a_bits)
    gb0 = quantize_signal(-sn[0], fe, F, VEC, counts, True)
    gb1 = quantize_signal(sn[1] * cs[0], 2 * fe, F, VEC, counts, True)
    gb2 = quantize_signal(cs[1] * cs[0], 2 * fe, F, VEC, counts, True)
    g = np.empty(3, np.int64)
    for i in range(3):
        g[i] = quantize_signal(btoc[i, 0] * gb0 + btoc[i, 1] * gb1 + btoc[i, 2] * gb2, fb + fv, F, VEC, counts, True)
    a = quantize_signal(g[0] * C[C_ASPECT], fv + fb, F, VEC, counts, True)
    b = g[1]
    s = quantize_signal(a * a + b * b, 2 * fv, F, NORM_SQ, counts, True)
    if s <= 0:
        return
    y, e, _ = _rsqrt(s, fns, F, counts, C, seed)
    nu = quantize_signal(a * y, fv + fr + e, F, NORMAL, counts, True)
    nv = quantize_signal(b * y, fv + fr + e, F, NORMAL, counts, True)
    t = quantize_signal(g[2] * C[C_FY], fv + ff, F, COORD, counts, True)
    off = quantize_signal(-(t * y), fc + fr + e, F, COORD, counts, True)
    s2, f2 = exact_add(C[C_CX], fc, off * nu, fc + fnl)
    fu = quantize_signal(s2, f2, F, COORD, counts, True)
    s2, f2 = exact_add(C[C_CY], fc, off * nv, fc + fnl)
    fv_ = quantize_signal(s2, f2, F, COORD, counts, True)
    part = np.zeros(6, np.int64)
    if not _visible_part(fu, fv_, nu, nv, off, F, counts, C, seed, part):
        return
    tm = quantize_signal(part[0] + part[1], fc + 1, F, COORD, counts, True)
    s2, f2 = exact_add(fu, fc, tm * nv, fc + fnl)
    cu = quantize_signal(s2, f2, F, COORD, counts, True)
    s2, f2 = exact_add(fv_, fc, -(tm * nu), fc + fnl)
    cv = quantize_signal(s2, f2, F, COORD, counts, True)
    out[0] = 1
    out[5], out[6], out[7], out[8] = cu, cv, nu, nv
    # The search.
    h, w = img.shape
    n_rot = rot_cos.shape[0]
    n_grid = shifts.shape[0]
    gap2 = 2 * C[C_GAP]
    n_cand = n_grid - gap2
    acc = np.zeros((n_rot, n_cand), np.int64)
    cnt = np.zeros((n_rot, n_cand), np.int64)
    nrs = np.empty((n_rot, 2), np.int64)
    inside = np.empty(n_grid, np.bool_)
    vals = np.empty(n_grid, np.int64)
    distort = C[C_DISTORT] != 0
    for r in range(n_rot):
        nru = quantize_signal(rot_cos[r] * nu - rot_sin[r] * nv, ftr + fnl, F, NORMAL, counts, True)
        nrv = quantize_signal(rot_sin[r] * nu + rot_cos[r] * nv, ftr + fnl, F, NORMAL, counts, True)
        nrs[r, 0], nrs[r, 1] = nru, nrv
        for i in range(offsets.shape[0]):
            s2, f2 = exact_add(cu, fc, offsets[i] * nrv, fc + fnl)
            bu = quantize_signal(s2, f2, F, COORD, counts, True)
            s2, f2 = exact_add(cv, fc, -(offsets[i] * nru), fc + fnl)
            bv = quantize_signal(s2, f2, F, COORD, counts, True)
            for j in range(n_grid):
                s2, f2 = exact_add(bu, fc, shifts[j] * nru, fc + fnl)
                pu = quantize_signal(s2, f2, F, COORD, counts, True)
                s2, f2 = exact_add(bv, fc, shifts[j] * nrv, fc + fnl)
                pv = quantize_signal(s2, f2, F, COORD, counts, True)
                ok = pu >= C[C_BU0] and pu <= C[C_BU1] and pv >= C[C_BV0] and pv <= C[C_BV1]
                inside[j] = False
                vals[j] = 0
                if ok:
                    if distort:
                        pu, pv = distort_point(pu, pv, F, counts, C, True)
                    iu = quantize_signal(pu, fc, F, ADDRESS, counts, True)
                    iv = quantize_signal(pv, fc, F, ADDRESS, counts, True)
                    if iu >= 0 and iu < w and iv >= 0 and iv < h:
                        inside[j] = True
                        vals[j] = np.int64(img[iv, iu])
            for q in range(n_cand):
                if inside[q] and inside[q + gap2]:
                    dd = quantize_signal(vals[q] - vals[q + gap2], 0, F, DIFF, counts, True)
                    s2, f2 = exact_add(acc[r, q], facc, dd, fdiff)
                    acc[r, q] = quantize_signal(s2, f2, F, ACC, counts, True)
                    cnt[r, q] += 1
    br, bq, ba, bc = -1, -1, 0, 0
    for r in range(n_rot):
        for q in range(n_cand):
            n = cnt[r, q]
            if n >= C[C_MIN_PAIRS] and (br < 0 or acc[r, q] * bc > ba * n):
                br, bq, ba, bc = r, q, acc[r, q], n
    if br < 0:
        return
    # Post-calculation.
    wu, wv = nrs[br, 0], nrs[br, 1]
    sh = shifts[bq + C[C_GAP]]
    s2, f2 = exact_add(cu, fc, sh * wu, fc + fnl)
    pu = quantize_signal(s2, f2, F, COORD, counts, True)
    s2, f2 = exact_add(cv, fc, sh * wv, fc + fnl)
    pv = quantize_signal(s2, f2, F, COORD, counts, True)
    off = quantize_signal(wu * (pu - C[C_CX]) + wv * (pv - C[C_CY]), fnl + fc, F, COORD, counts, True)
    s2, f2 = exact_add(C[C_CX], fc, off * wu, fc + fnl)
    fu = quantize_signal(s2, f2, F, COORD, counts, True)
    s2, f2 = exact_add(C[C_CY], fc, off * wv, fc + fnl)
    fv_ = quantize_signal(s2, f2, F, COORD, counts, True)
    found = _visible_part(fu, fv_, wu, wv, off, F, counts, C, seed, part)
    out[0], out[1], out[2], out[3], out[4] = 2, br, bq, ba, bc
    out[9], out[10], out[11], out[12] = pu, pv, wu, wv
    if found:
        out[13], out[14], out[15], out[16] = part[2], part[3], part[4], part[5]
        out[17] = 1


class FastPath:
    """The fast path for one set of ROMs (a design, camera, mount and search)."""

    def __init__(self, roms: Roms) -> None:
        self.roms = roms
        self.table = format_table(roms.design)
        self.consts = pack_consts(roms)
        self.btoc = np.ascontiguousarray(roms.btoc, dtype=np.int64)

    def run(self, img: np.ndarray, pitch_deg: float, roll_deg: float) -> FxResult:
        """The datapath on one frame (2-D integer image), like ``apy_model.run_frame``."""
        design: Design = self.roms.design
        counts = np.zeros(len(SIGNALS), np.int64)
        angles = np.zeros(2, np.int64)
        for k, deg in enumerate((pitch_deg, roll_deg)):
            code, over = from_double(deg / 360.0, design["angle"])
            angles[k] = code
            counts[ANGLE] += int(over)
        out = np.zeros(18, np.int64)
        r = self.roms
        run_kernel(img, self.table, self.consts, angles, counts, r.euler_sin, self.btoc, r.rsqrt_seed,
                   r.rot_cos, r.rot_sin, r.offsets, r.shifts, out)  # fmt: skip
        overflows = {s: int(counts[i]) for i, s in enumerate(SIGNALS)}
        status = int(out[0])
        if status == 0:
            return FxResult(False, "prior off the image", overflows=overflows)
        res = FxResult(False, "no candidate", prior_center=(int(out[5]), int(out[6])),
                       prior_normal=(int(out[7]), int(out[8])), overflows=overflows)  # fmt: skip
        if status == 2:
            res.valid, res.reason = True, ""
            res.rotation, res.shift, res.acc, res.count = (int(x) for x in out[1:5])
            res.point, res.normal = (int(out[9]), int(out[10])), (int(out[11]), int(out[12]))
            res.ends = tuple(int(x) for x in out[13:17])
            res.ends_found = bool(out[17])
        return res
