"""The reference model of the fixed-point datapath, block by block, in apytypes.

Every operation is exact in apytypes (a product keeps all bits, a sum one more integer bit);
each named signal is then cast to its format with the format's quantization and overflow, and
an overflow (the value before the overflow handling differs from the one after) is counted for
that signal. The blocks follow the paper's Figures 11-13:

- pre-calculation: Euler sine ROM (quarter wave, no interpolation), world down in the camera
  frame through the body-to-camera ROM (the third column of the world-to-camera matrix; the
  other columns and yaw feed nothing a flat-earth horizon needs), the pixel normal normalized
  by a reciprocal square root (seed ROM and Newton steps), the horizon's foot point, and the
  centre of its visible part from the first and last of ``M`` end-point samples that image
  inside the frame (as ``detector.prior`` does);
- search: rotation ROM, rotated normal and base points, grid points along the normal, a box
  test in ideal pixels (points outside cannot image inside, so their distortion is not
  evaluated), the distortion (r^2, Horner 1 + r^2 (k1 + k2 r^2)), the pixel address rounded
  half up, the inside test, sky-minus-ground differences, the accumulator and the running best
  (compared exactly by cross-multiplying sums and counts, no divider);
- post-calculation: the winner's centre point and normal, and the distorted curve's end points.

The fast path (``detector.fpga.fast``) repeats this operation by operation on int64 codes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from apytypes import APyFixedArray, OverflowMode, QuantizationMode
from horizon_bench.detector.fpga.fixed import rsqrt_exponent, seed_index, sine_lookup
from horizon_bench.detector.fpga.formats import SIGNALS, Design
from horizon_bench.detector.fpga.roms import Roms

_Q = {"TRN": QuantizationMode.TRN, "RND": QuantizationMode.RND}
_O = {"WRAP": OverflowMode.WRAP, "SAT": OverflowMode.SAT}


@dataclass
class FxResult:
    """What the datapath outputs for one frame (codes where the hardware would output codes)."""

    valid: bool
    reason: str = ""
    rotation: int = -1
    shift: int = -1  # candidate index 0 .. 2K
    acc: int = 0  # winner's accumulated difference (acc code)
    count: int = 0  # winner's pair count
    prior_center: tuple[int, int] = (0, 0)  # coord codes
    prior_normal: tuple[int, int] = (0, 0)  # normal codes
    point: tuple[int, int] = (0, 0)  # winner's centre point (coord codes)
    normal: tuple[int, int] = (0, 0)  # winner's normal (normal codes)
    ends: tuple[int, int, int, int] = (0, 0, 0, 0)  # distorted curve's end points u0, v0, u1, v1 (coord)
    ends_found: bool = False
    overflows: dict[str, int] = field(default_factory=dict)


class Apy:
    """Casts to the design's formats with overflow counting."""

    def __init__(self, design: Design) -> None:
        self.design = design
        self.counts = dict.fromkeys(SIGNALS, 0)

    def word(self, codes, signal: str) -> APyFixedArray:
        """Codes of ``signal``'s format as an array (unsigned formats carry one more, sign, bit)."""
        f = self.design[signal]
        c = np.atleast_1d(np.asarray(codes, dtype=np.int64))
        return APyFixedArray(c, int_bits=f.integer + (0 if f.signed else 1), frac_bits=f.frac)

    def cast(self, x: APyFixedArray, signal: str, active: np.ndarray | None = None) -> APyFixedArray:
        """``x`` quantized and overflow-handled as ``signal``'s format; overflows counted.

        Results are rebuilt from their bit patterns and compared through their codes: apytypes
        0.5.1 can keep stale high limbs after casting a value wider than 64 bits down, which
        its comparisons then read (its ``to_bits`` is right)."""
        f = self.design[signal]
        q, o = _Q[f.quant], _O[f.overflow]
        wide = self.codes(x.cast(int_bits=max(x.int_bits, f.integer, 2 - f.frac) + 1, frac_bits=f.frac,
                                 quantization=q, overflow=OverflowMode.WRAP))  # fmt: skip
        narrow = max(f.integer + 2, 2 - x.frac_bits)
        if f.frac > x.frac_bits and x.int_bits > narrow:
            # apytypes 0.5.1 overflows int64 internally when a cast adds fraction bits to a large
            # value (a value that overflows the target): narrow it first at its own LSB, which
            # keeps the result (SAT: still beyond the same end; WRAP: the same residue).
            mode = OverflowMode.SAT if f.overflow == "SAT" else OverflowMode.WRAP
            x = x.cast(int_bits=narrow, frac_bits=x.frac_bits, overflow=mode)
        wide_int = max(x.int_bits, f.integer, 2 - f.frac) + 1
        if f.signed:
            y = self.clean(x.cast(int_bits=f.integer, frac_bits=f.frac, quantization=q, overflow=o))
        elif f.overflow == "WRAP":
            w = self.clean(x.cast(int_bits=f.integer + 1, frac_bits=f.frac, quantization=q, overflow=OverflowMode.WRAP))
            lift = APyFixedArray((np.asarray(self.codes(w) < 0, dtype=np.int64) << f.word), int_bits=f.integer + 2,
                                 frac_bits=f.frac)  # fmt: skip
            y = self.clean((w + lift).cast(int_bits=f.integer + 1, frac_bits=f.frac))
        else:
            w = self.clean(x.cast(int_bits=wide_int, frac_bits=f.frac, quantization=q, overflow=OverflowMode.WRAP))
            top = APyFixedArray(np.full(w.shape, f.max_code, np.int64), int_bits=f.integer + 1, frac_bits=f.frac)
            low, high = wide < 0, wide > f.max_code
            keep = self._mask(~(low | high))
            y = self.clean((w * keep + top * self._mask(high)).cast(int_bits=f.integer + 1, frac_bits=f.frac))
        over = np.asarray(self.codes(y) != wide, dtype=bool)
        if active is not None:
            over = over & active
        self.counts[signal] += int(np.count_nonzero(over))
        return y

    @classmethod
    def clean(cls, x: APyFixedArray) -> APyFixedArray:
        """The same array rebuilt from its codes (see :meth:`cast`)."""
        return APyFixedArray(cls.codes(x).astype(np.int64), int_bits=x.int_bits, frac_bits=x.frac_bits)

    @staticmethod
    def _mask(m: np.ndarray) -> APyFixedArray:
        return APyFixedArray(np.asarray(m, dtype=np.int64), int_bits=2, frac_bits=0)

    @staticmethod
    def codes(x: APyFixedArray) -> np.ndarray:
        """Signed integer codes of an array (its own fraction bits); Python ints beyond 63 bits."""
        w = x.bits
        if w <= 63:
            bits = np.asarray(x.to_bits(), dtype=np.int64).reshape(x.shape)
            return np.where(bits >= (1 << (w - 1)), bits - (1 << w), bits)
        flat = [b - (1 << w) if b >= (1 << (w - 1)) else b for b in np.ravel(np.asarray(x.to_bits(), dtype=object))]
        return np.array(flat, dtype=object).reshape(x.shape)

    def from_doubles(self, values, signal: str) -> APyFixedArray:
        """The float boundary: doubles converted (exactly, then cast) to ``signal``'s format."""
        exact = APyFixedArray.from_float(np.asarray(values, dtype=float), int_bits=40, frac_bits=90)
        return self.cast(exact, signal)


def pow2(e: int) -> APyFixedArray:
    """The exact constant 2^e (a shift in hardware)."""
    return APyFixedArray(np.array([1], np.int64), int_bits=2 + e, frac_bits=-e)


def ints(values) -> APyFixedArray:
    """Small integers (counters) as exact fixed-point values."""
    return APyFixedArray(np.asarray(values, dtype=np.int64), int_bits=40, frac_bits=0)


def rsqrt(ap: Apy, roms: Roms, s: APyFixedArray, signal: str) -> tuple[APyFixedArray, int, APyFixedArray]:
    """(y, e, s_n) with ``s = s_n 4^e``, s_n in [0.25, 1) and ``1/sqrt(s) ~ y 2^-e`` (rsqrt format).

    A positive ``s`` is normalized by an even shift, a seed read from the ROM cell of s_n, then
    ``y <- y (3 - s_n y^2) / 2`` for the design's Newton steps."""
    d = ap.design
    e = int(rsqrt_exponent(int(ap.codes(s)[0]), d[signal].frac))
    sn = ap.cast(s * pow2(-2 * e), "rsqrt")
    cells = len(roms.rsqrt_seed)
    y = ap.word([roms.rsqrt_seed[seed_index(int(ap.codes(sn)[0]), d["rsqrt"].frac, d.rsqrt_seed_bits, cells)]], "rsqrt")
    three = ap.word([roms.rsqrt_three], "rsqrt")
    for _ in range(d.newton_steps):
        t = ap.cast(sn * y, "rsqrt")
        t = ap.cast(t * y, "rsqrt")
        u = ap.cast(three - t, "rsqrt")
        y = ap.cast(y * u * pow2(-1), "rsqrt")
    return y, e, sn


def distort(ap: Apy, roms: Roms, pu, pv, active=None):
    """Ideal pixels to distorted pixels (coord format)."""
    cx, cy = (ap.word([c], "coord") for c in roms.principal)
    ifx, ify = (ap.word([c], "inv_focal") for c in roms.inv_focal)
    fx, fy = (ap.word([c], "focal") for c in roms.focal)
    k1, k2 = (ap.word([c], "kcoef") for c in roms.kcoef)
    x = ap.cast((pu - cx) * ifx, "norm", active)
    y = ap.cast((pv - cy) * ify, "norm", active)
    r2 = ap.cast(x * x + y * y, "r2", active)
    p = ap.cast(k2 * r2, "poly", active)
    p = ap.cast(p + k1, "poly", active)
    p = ap.cast(p * r2, "poly", active)
    p = ap.cast(p + ap.word([roms.poly_one], "poly"), "poly", active)
    xd = ap.cast(x * p, "norm", active)
    yd = ap.cast(y * p, "norm", active)
    return ap.cast(xd * fx + cx, "coord", active), ap.cast(yd * fy + cy, "coord", active)


def inside_frame(roms: Roms, cu: np.ndarray, cv: np.ndarray) -> np.ndarray:
    """Coord codes inside ``[-0.5, w - 0.5] x [-0.5, h - 0.5]`` (edges included)."""
    half = 1 << (roms.design["coord"].frac - 1)
    w, h = roms.camera.width, roms.camera.height
    return (cu >= -half) & (cu <= (2 * w - 1) * half) & (cv >= -half) & (cv <= (2 * h - 1) * half)


def visible_part(ap: Apy, roms: Roms, fu, fv, nu, nv, d):
    """End-point sampling of the line through foot (fu, fv) with normal n at offset d (px):
    (t_first, t_last, distorted first u, v, last u, v) as arrays, or None when it misses the image."""
    r2 = ap.word([roms.radius_sq], "dist_sq")
    if not bool(np.asarray(d * d < r2)[0]):
        return None
    q = ap.cast(r2 - d * d, "dist_sq")
    if int(ap.codes(q)[0]) <= 0:
        return None
    y, e, sn = rsqrt(ap, roms, q, "dist_sq")
    h = ap.cast(sn * y * pow2(e), "coord")
    st = ap.cast(h * ap.word([roms.tstep], "btoc"), "coord")
    t = ap.cast(ints(np.arange(roms.endpoint_samples)) * st - h, "coord")
    pu = ap.cast(fu + t * nv, "coord")
    pv = ap.cast(fv - t * nu, "coord")
    if roms.camera_distortion:
        pu, pv = distort(ap, roms, pu, pv)
    cu, cv = ap.codes(pu), ap.codes(pv)
    idx = np.flatnonzero(inside_frame(roms, cu, cv))
    if idx.size == 0:
        return None
    f, last = int(idx[0]), int(idx[-1])
    tc = ap.codes(t)
    return tc[f], tc[last], (cu[f], cv[f], cu[last], cv[last])


def precalc(ap: Apy, roms: Roms, pitch_deg: float, roll_deg: float):
    """Figure 11 and the prior's centre: (centre u, v, normal u, v) arrays, or a reason string."""
    d = ap.design
    ang = ap.from_doubles([pitch_deg / 360.0, roll_deg / 360.0], "angle")
    k = ap.codes(ap.cast(ang, "trig_addr"))
    a_bits = d["trig_addr"].word
    quarter = 1 << (a_bits - 2)
    sin = [sine_lookup(int(kk), roms.euler_sin, a_bits) for kk in k]
    cos = [sine_lookup(int(kk) + quarter, roms.euler_sin, a_bits) for kk in k]
    sp, sr = ap.word([sin[0]], "euler_trig"), ap.word([sin[1]], "euler_trig")
    cp, cr = ap.word([cos[0]], "euler_trig"), ap.word([cos[1]], "euler_trig")
    gb = [ap.cast(-sp, "vec"), ap.cast(sr * cp, "vec"), ap.cast(cr * cp, "vec")]
    c = [[ap.word([roms.btoc[i, j]], "btoc") for j in range(3)] for i in range(3)]
    g = [ap.cast(c[i][0] * gb[0] + c[i][1] * gb[1] + c[i][2] * gb[2], "vec") for i in range(3)]
    a = ap.cast(g[0] * ap.word([roms.aspect], "btoc"), "vec")
    b = g[1]
    s = ap.cast(a * a + b * b, "norm_sq")
    if int(ap.codes(s)[0]) <= 0:
        return "prior off the image"
    y, e, _ = rsqrt(ap, roms, s, "norm_sq")
    scale = pow2(-e)
    nu = ap.cast(a * y * scale, "normal")
    nv = ap.cast(b * y * scale, "normal")
    t = ap.cast(g[2] * ap.word([roms.focal[1]], "focal"), "coord")
    off = ap.cast(-(t * y * scale), "coord")
    cx, cy = (ap.word([cc], "coord") for cc in roms.principal)
    fu = ap.cast(cx + off * nu, "coord")
    fv = ap.cast(cy + off * nv, "coord")
    part = visible_part(ap, roms, fu, fv, nu, nv, off)
    if part is None:
        return "prior off the image"
    t0, t1, _ = part
    tm = ap.cast((ap.word([t0], "coord") + ap.word([t1], "coord")) * pow2(-1), "coord")
    return ap.cast(fu + tm * nv, "coord"), ap.cast(fv - tm * nu, "coord"), nu, nv


def search(ap: Apy, roms: Roms, img: np.ndarray, cu, cv, nu, nv):
    """Figures 12/13: accumulators and pair counts of every candidate, and the rotated normals."""
    sp = roms.spec
    cr = ap.word(roms.rot_cos[:, None, None], "rot_trig")
    sr = ap.word(roms.rot_sin[:, None, None], "rot_trig")
    nru = ap.cast(cr * nu - sr * nv, "normal")  # (R, 1, 1)
    nrv = ap.cast(sr * nu + cr * nv, "normal")
    o = ap.word(roms.offsets[None, :, None], "coord")
    bu = ap.cast(cu + o * nrv, "coord")  # rotated direction = (nrv, -nru)
    bv = ap.cast(cv - o * nru, "coord")
    t = ap.word(roms.shifts[None, None, :], "coord")
    pu = ap.cast(bu + t * nru, "coord")
    pv = ap.cast(bv + t * nrv, "coord")
    qu, qv = ap.codes(pu), ap.codes(pv)
    u0, u1, v0, v1 = roms.box
    active = (qu >= u0) & (qu <= u1) & (qv >= v0) & (qv <= v1)
    if sp.distort:
        pu, pv = distort(ap, roms, pu, pv, active)
    iu = ap.codes(ap.cast(pu, "address", active))
    iv = ap.codes(ap.cast(pv, "address", active))
    h, w = img.shape
    inside = active & (iu >= 0) & (iu < w) & (iv >= 0) & (iv < h)
    vals = np.where(inside, img[np.clip(iv, 0, h - 1), np.clip(iu, 0, w - 1)].astype(np.int64), 0)
    n_cand = 2 * sp.shift_steps + 1
    gap2 = 2 * sp.gap_steps
    ok = inside[:, :, :n_cand] & inside[:, :, gap2 : gap2 + n_cand]  # (R, S, Q)
    sky = APyFixedArray(vals[:, :, :n_cand], int_bits=18, frac_bits=0)
    ground = APyFixedArray(vals[:, :, gap2 : gap2 + n_cand], int_bits=18, frac_bits=0)
    diff = ap.cast(sky - ground, "diff", ok)
    acc = ap.word(np.zeros((ok.shape[0], n_cand), np.int64), "acc")
    for i in range(ok.shape[1]):
        oki = ok[:, i, :]
        acc = ap.cast(acc + diff[:, i, :] * Apy._mask(oki), "acc", oki)
    return ap.codes(acc), ok.sum(axis=1), nru, nrv


def best_candidate(acc: np.ndarray, count: np.ndarray, min_pairs: int) -> tuple[int, int]:
    """The running best in scan order (rotation outer, shift inner); the first of equals wins."""
    best = (-1, -1)
    ba, bc = 0, 0
    for r in range(acc.shape[0]):
        for q in range(acc.shape[1]):
            n = int(count[r, q])
            if n >= min_pairs and (best[0] < 0 or int(acc[r, q]) * bc > ba * n):
                best, ba, bc = (r, q), int(acc[r, q]), n
    return best


def run_frame(design: Design, roms: Roms, img: np.ndarray, pitch_deg: float, roll_deg: float) -> FxResult:
    """The whole datapath on one frame (a 2-D integer image) with the AHRS pitch and roll in degrees."""
    ap = Apy(design)
    pre = precalc(ap, roms, pitch_deg, roll_deg)
    if isinstance(pre, str):
        return FxResult(False, pre, overflows=ap.counts)
    cu, cv, nu, nv = pre
    acc, count, nru, nrv = search(ap, roms, img, cu, cv, nu, nv)
    r, q = best_candidate(acc, count, roms.spec.min_pairs)
    res = FxResult(False, "no candidate", prior_center=(int(ap.codes(cu)[0]), int(ap.codes(cv)[0])),
                   prior_normal=(int(ap.codes(nu)[0]), int(ap.codes(nv)[0])), overflows=ap.counts)  # fmt: skip
    if r < 0:
        return res
    # Post-calculation: the winner's centre point and normal, then its curve's end points.
    wu = ap.word([ap.codes(nru)[r, 0, 0]], "normal")
    wv = ap.word([ap.codes(nrv)[r, 0, 0]], "normal")
    shift = ap.word([roms.shifts[q + roms.spec.gap_steps]], "coord")
    pu = ap.cast(cu + shift * wu, "coord")
    pv = ap.cast(cv + shift * wv, "coord")
    cx, cy = (ap.word([c], "coord") for c in roms.principal)
    off = ap.cast(wu * (pu - cx) + wv * (pv - cy), "coord")
    fu = ap.cast(cx + off * wu, "coord")
    fv = ap.cast(cy + off * wv, "coord")
    part = visible_part(ap, roms, fu, fv, wu, wv, off)
    res.valid, res.reason, res.rotation, res.shift = True, "", r, q
    res.acc, res.count = int(acc[r, q]), int(count[r, q])
    res.point = (int(ap.codes(pu)[0]), int(ap.codes(pv)[0]))
    res.normal = (int(ap.codes(wu)[0]), int(ap.codes(wv)[0]))
    if part is not None:
        res.ends = tuple(int(x) for x in part[2])
        res.ends_found = True
    res.overflows = ap.counts
    return res
