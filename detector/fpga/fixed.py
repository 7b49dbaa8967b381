"""Integer primitives of ``ap_fixed`` arithmetic: quantization, overflow, and the float boundary.

A value is an integer code ``c`` with ``f`` fraction bits (value ``c * 2^-f``). Re-quantizing to
a format drops or adds fraction bits (``TRN``: floor; ``RND``: floor after adding half an LSB),
then handles overflow (``SAT``: clamp; ``WRAP``: keep the low W bits, two's complement when
signed). The functions are numba-compiled so the fast path calls them; from Python they take
ints within int64. :func:`from_double` is the exact (rational) conversion at the float boundary.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from horizon_bench.detector.fpga.formats import SIGNALS, Design, Format
from numba import njit

TRN, RND = 0, 1
WRAP, SAT = 0, 1
# Columns of the format table the fast path reads: word, frac, signed, quant, overflow.
W_, F_, S_, Q_, O_ = range(5)


def format_row(fmt: Format) -> np.ndarray:
    """A format as the fast path's table row."""
    quant = RND if fmt.quant == "RND" else TRN
    overflow = SAT if fmt.overflow == "SAT" else WRAP
    return np.array([fmt.word, fmt.frac, int(fmt.signed), quant, overflow], dtype=np.int64)


def format_table(design: Design) -> np.ndarray:
    """All signals' rows, indexed like :data:`formats.SIGNALS`."""
    return np.stack([format_row(design[s]) for s in SIGNALS])


@njit(cache=True, nogil=True)
def shift_quantize(x: int, shift: int, quant: int) -> int:
    """Drop ``shift`` fraction bits of code ``x`` (TRN floor, RND half up); a negative shift adds bits.

    A left shift must not leave int64; the caller guarantees it (see :func:`requantize`)."""
    if shift <= 0:
        return x << (-shift)
    if shift >= 63:  # every int64 code is below half an LSB of the result
        if quant == RND:
            return 0
        return -1 if x < 0 else 0
    if quant == RND:
        return (x + (1 << (shift - 1))) >> shift
    return x >> shift


@njit(cache=True, nogil=True)
def handle_overflow(x: int, word: int, signed: int, mode: int) -> tuple[int, bool]:
    """Code ``x`` fitted into ``word`` bits: (code, overflowed). SAT clamps, WRAP keeps the low bits."""
    if signed:
        lo = -(1 << (word - 1))
        hi = (1 << (word - 1)) - 1
    else:
        lo = 0
        hi = (1 << word) - 1
    if lo <= x <= hi:
        return x, False
    if mode == SAT:
        return (lo if x < lo else hi), True
    m = x & ((1 << word) - 1)
    if signed and m > hi:
        m -= 1 << word
    return m, True


@njit(cache=True, nogil=True)
def requantize(x: int, f_in: int, word: int, frac: int, signed: int, quant: int, mode: int) -> tuple[int, bool]:
    """Code ``x`` (``f_in`` fraction bits) cast to a format: (code, overflowed)."""
    shift = f_in - frac
    if shift < 0:
        # Adding fraction bits is exact but may leave int64 for a huge code; then the result
        # certainly overflows a word of at most 31 bits, and wrapping keeps only its low bits.
        s = -shift
        if x != 0 and (s >= 62 or abs(x) >= (1 << (62 - s))):
            if mode == SAT:
                return handle_overflow(-(1 << 40) if x < 0 else (1 << 40), word, signed, mode)[0], True
            if s >= word:
                return 0, True
            low = x & ((1 << (word - s)) - 1)
            return handle_overflow(low << s, word, signed, WRAP)[0], True
    q = shift_quantize(x, shift, quant)
    return handle_overflow(q, word, signed, mode)


def requantize_fmt(x: int, f_in: int, fmt: Format) -> tuple[int, bool]:
    """:func:`requantize` with a :class:`Format`."""
    r = format_row(fmt)
    return requantize(x, f_in, int(r[W_]), int(r[F_]), int(r[S_]), int(r[Q_]), int(r[O_]))


def from_double(x: float, fmt: Format) -> tuple[int, bool]:
    """A double converted exactly (as a rational) to a format's code: (code, overflowed).

    This is the float boundary of the datapath (AHRS angles, calibration constants)."""
    if not math.isfinite(x):
        raise ValueError(f"cannot convert {x!r} to fixed point")
    scaled = Fraction(x) * (Fraction(2) ** fmt.frac)
    q = math.floor(scaled + Fraction(1, 2)) if fmt.quant == "RND" else math.floor(scaled)
    lo, hi = fmt.min_code, fmt.max_code
    if lo <= q <= hi:
        return q, False
    if fmt.overflow == "SAT":
        return (lo if q < lo else hi), True
    m = q % (1 << fmt.word)
    if fmt.signed and m > hi:
        m -= 1 << fmt.word
    return m, True


@njit(cache=True, nogil=True)
def sine_lookup(k: int, table: np.ndarray, a_bits: int) -> int:
    """sin of the angle ``k / 2^a_bits`` turns from a quarter-wave table of ``2^(a_bits-2) + 1`` words."""
    quarter = 1 << (a_bits - 2)
    k = k & ((1 << a_bits) - 1)
    quadrant = k >> (a_bits - 2)
    m = k & (quarter - 1)
    if quadrant == 0:
        return table[m]
    if quadrant == 1:
        return table[quarter - m]
    if quadrant == 2:
        return -table[m]
    return -table[quarter - m]


@njit(cache=True, nogil=True)
def rsqrt_exponent(code: int, frac: int) -> int:
    """The e with ``value / 4^e`` in [0.25, 1) for a positive code with ``frac`` fraction bits."""
    m = 0
    c = code
    while c > 0:
        m += 1
        c >>= 1
    return (m - frac + 1) // 2


@njit(cache=True, nogil=True)
def seed_index(code: int, frac: int, seed_bits: int, cells: int) -> int:
    """Cell of the rsqrt seed ROM for a normalized value in [0.25, 1) (code with ``frac`` bits)."""
    if frac >= seed_bits:
        top = code >> (frac - seed_bits)
    else:
        top = code << (seed_bits - frac)
    i = top - (1 << (seed_bits - 2))
    return min(max(i, 0), cells - 1)
