"""Quantization and overflow of each primitive, against integer arithmetic written here from the
ap_fixed rules (floor, round half up, saturate at both ends, wrap modulo 2^W) and against apytypes."""

from __future__ import annotations

import math
import zlib
from fractions import Fraction

import numpy as np
import pytest
from apytypes import APyFixedArray, QuantizationMode
from horizon_bench.detector.fpga.apy_model import Apy
from horizon_bench.detector.fpga.fixed import from_double, requantize_fmt, sine_lookup
from horizon_bench.detector.fpga.formats import SIGNALS, Design, Format


def reference(value: Fraction, fmt: Format) -> tuple[int, bool]:
    """ap_fixed assignment of an exact rational, from the definition."""
    scaled = value * 2**fmt.frac
    if fmt.quant == "RND":
        q = math.floor(scaled + Fraction(1, 2))  # half up: towards +inf at the tie
    else:
        q = math.floor(scaled)  # AP_TRN: towards -inf
    lo = -(2 ** (fmt.word - 1)) if fmt.signed else 0
    hi = lo + 2**fmt.word - 1
    if lo <= q <= hi:
        return q, False
    if fmt.overflow == "SAT":
        return max(lo, min(hi, q)), True
    return (q - lo) % 2**fmt.word + lo, True  # two's complement (or unsigned) wrap


def test_apytypes_modes_are_ap_fixed_modes():
    # TRN is round towards minus infinity and RND ties towards plus infinity, as AP_TRN / AP_RND.
    assert QuantizationMode.TRN.value == QuantizationMode.TO_NEG.value
    assert QuantizationMode.RND.value == QuantizationMode.TIES_POS.value


@pytest.mark.parametrize(
    ("code", "f_in", "fmt", "expected"),
    [
        # round half up: -2.5 -> -2, 2.5 -> 3, -2.75 -> -3 (F = 0)
        (-5, 1, Format(8, 8, True, "RND", "SAT"), (-2, False)),
        (5, 1, Format(8, 8, True, "RND", "SAT"), (3, False)),
        (-11, 2, Format(8, 8, True, "RND", "SAT"), (-3, False)),
        # truncation towards minus infinity: -2.25 -> -3, 2.75 -> 2
        (-9, 2, Format(8, 8, True, "TRN", "SAT"), (-3, False)),
        (11, 2, Format(8, 8, True, "TRN", "SAT"), (2, False)),
        # saturation at both ends of ap_fixed<4,4>: [-8, 7]
        (9, 0, Format(4, 4, True, "TRN", "SAT"), (7, True)),
        (-9, 0, Format(4, 4, True, "TRN", "SAT"), (-8, True)),
        (-8, 0, Format(4, 4, True, "TRN", "SAT"), (-8, False)),
        # wrap-around: 9 -> -7, -9 -> 7 in 4 bits; unsigned 4 bits: 17 -> 1, -1 -> 15
        (9, 0, Format(4, 4, True, "TRN", "WRAP"), (-7, True)),
        (-9, 0, Format(4, 4, True, "TRN", "WRAP"), (7, True)),
        (17, 0, Format(4, 4, False, "TRN", "WRAP"), (1, True)),
        (-1, 0, Format(4, 4, False, "TRN", "WRAP"), (15, True)),
        # unsigned saturation: negative -> 0, large -> 15
        (-3, 0, Format(4, 4, False, "RND", "SAT"), (0, True)),
        (40, 0, Format(4, 4, False, "RND", "SAT"), (15, True)),
        # rounding up into overflow: 7.5 rounds to 8, which saturates to 7 in ap_fixed<4,4>
        (15, 1, Format(4, 4, True, "RND", "SAT"), (7, True)),
        # adding fraction bits is exact
        (-3, 0, Format(8, 4, True, "TRN", "SAT"), (-48, False)),
    ],
)
def test_requantize_cases(code, f_in, fmt, expected):
    assert requantize_fmt(code, f_in, fmt) == expected
    assert reference(Fraction(code) * Fraction(2) ** -f_in, fmt) == expected


FORMATS = [
    Format(w, i, s, q, o)
    for w, i in ((1, 1), (5, 2), (12, 0), (16, -3), (20, 24), (31, 9))
    for s in (True, False)
    for q in ("TRN", "RND")
    for o in ("WRAP", "SAT")
]


@pytest.mark.parametrize("fmt", FORMATS, ids=lambda f: f.hls)
def test_requantize_random_against_reference_and_apytypes(fmt):
    gen = np.random.default_rng(zlib.crc32(fmt.hls.encode()))
    f_in = int(gen.integers(-4, 40))
    codes = gen.integers(-(2**45), 2**45, 300) >> gen.integers(0, 45, 300)
    design = Design("t", {**dict.fromkeys(SIGNALS, Format(8, 4)), "acc": fmt})
    ap = Apy(design)
    wide = APyFixedArray(codes.astype(np.int64), int_bits=48 - f_in, frac_bits=f_in)
    got_apy = Apy.codes(ap.cast(wide, "acc"))
    n_over = 0
    for c, a in zip(codes.tolist(), got_apy.tolist(), strict=True):
        want = reference(Fraction(c) * Fraction(2) ** -f_in, fmt)
        assert requantize_fmt(c, f_in, fmt) == want
        assert a == want[0]
        n_over += want[1]
    assert ap.counts["acc"] == n_over  # apytypes counts exactly the overflows of the definition


@pytest.mark.parametrize("fmt", FORMATS[::3], ids=lambda f: f.hls)
def test_float_boundary(fmt):
    gen = np.random.default_rng(7)
    design = Design("t", {**dict.fromkeys(SIGNALS, Format(8, 4)), "angle": fmt})
    xs = np.concatenate([gen.normal(0, 2.0**fmt.integer, 200), [0.5 * fmt.lsb, -0.5 * fmt.lsb, 1.5 * fmt.lsb]])
    got = Apy.codes(Apy(design).from_doubles(xs, "angle"))
    for x, g in zip(xs, got.tolist(), strict=True):
        want = reference(Fraction(float(x)), fmt)
        assert from_double(float(x), fmt) == want
        assert g == want[0]


def test_quarter_wave_sine_table():
    bits = 8
    table = np.round(np.sin(2 * np.pi * np.arange(2 ** (bits - 2) + 1) / 2**bits) * 1000).astype(np.int64)
    for k in range(-(2**bits), 2**bits):
        want = round(math.sin(2 * math.pi * k / 2**bits) * 1000)
        assert abs(sine_lookup(k, table, bits) - want) <= 1


def test_format_validation_names_field():
    with pytest.raises(ValueError, match=r"word = 40 .*\[1, 31\]"):
        Format(40, 4)
    with pytest.raises(ValueError, match="quant"):
        Format(8, 4, quant="ROUND")
    assert Format(24, 14, True, "RND", "SAT").hls == "ap_fixed<24,14,AP_RND,AP_SAT>"
    assert Format(8, 2, False, "TRN", "WRAP").hls == "ap_ufixed<8,2,AP_TRN,AP_WRAP>"
