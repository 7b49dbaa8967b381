"""The search's arithmetic as a list of fixed-point operations, shared by both hardware strategies.

Each operation is ``dst = rq(sum of products + addend)`` exactly as ``detector.fpga.fast`` writes
it: a product keeps all bits (fraction bits add), the sum aligns every term to the finest one
(``fast._add``), and ``rq`` re-quantizes to the destination's format (``fixed.requantize``: TRN
floor or RND half up, then SAT clamp or WRAP). The pipelined core gives every operation its own
multipliers and register stage; the area core runs them one product per cycle on one multiplier.
"""

from __future__ import annotations

from dataclasses import dataclass

from amaranth.hdl import Cat, Const, Mux, Value, signed
from horizon_bench.detector.fpga import fast
from horizon_bench.detector.fpga.formats import Format
from horizon_bench.detector.fpga.roms import Roms


@dataclass(frozen=True)
class Src:
    """An operand: a named signal of the environment, or a constant code; ``frac`` fraction bits."""

    frac: int
    name: str | None = None
    const: int | None = None

    def value(self, env: dict[str, Value]) -> Value:
        if self.name is not None:
            return env[self.name]
        return Const(int(self.const), signed(max(int(self.const).bit_length(), 1) + 1))


ONE = Src(0, const=1)
# Each operation's destination signal in the design (``formats.SIGNALS``).
SIGNAL_OF = {"nru": "normal", "nrv": "normal", "bu": "coord", "bv": "coord", "pu": "coord", "pv": "coord",
             "x": "norm", "y": "norm", "xd": "norm", "yd": "norm", "r2": "r2", "p1": "poly", "p2": "poly",
             "p3": "poly", "p4": "poly", "du": "coord", "dv": "coord"}  # fmt: skip


@dataclass(frozen=True)
class Term:
    """The product ``(a - a_sub) * b``, negated when ``neg``; ``a_sub`` has ``a``'s fraction bits."""

    a: Src
    b: Src
    a_sub: Src | None = None
    neg: bool = False

    @property
    def frac(self) -> int:
        return self.a.frac + self.b.frac

    def operands(self, env: dict[str, Value]) -> tuple[Value, Value]:
        """The multiplier's two inputs (the pre-subtraction applied)."""
        a = self.a.value(env)
        if self.a_sub is not None:
            a = a - self.a_sub.value(env)
        return a, self.b.value(env)


@dataclass(frozen=True)
class Op:
    """``dst = rq(sum(terms) + add)`` into format ``fmt`` (one or two product terms)."""

    dst: str
    fmt: Format
    terms: tuple[Term, ...]
    add: Src | None = None

    @property
    def signal(self) -> str:
        """The design's signal (format) this operation writes, as the emulation counts overflows."""
        return SIGNAL_OF[self.dst]

    @property
    def sum_frac(self) -> int:
        fr = [t.frac for t in self.terms] + ([self.add.frac] if self.add is not None else [])
        return max(fr)

    @property
    def sources(self) -> set[str]:
        names = set()
        for t in self.terms:
            names |= {s.name for s in (t.a, t.b, t.a_sub) if s is not None and s.name is not None}
        if self.add is not None and self.add.name is not None:
            names.add(self.add.name)
        return names

    def presum(self, products: list[Value], add: Value | None) -> Value:
        """The aligned sum of the terms' (un-negated) products and the addend, rounded and shifted
        to the destination's fraction bits, before the overflow handling (:func:`rq_post`)."""
        f = self.sum_frac
        total: Value | None = None
        for t, p in zip(self.terms, products, strict=True):
            v = (-p if t.neg else p) << (f - t.frac)
            total = v if total is None else total + v
        if self.add is not None:
            total = total + (add << (f - self.add.frac))
        return rq_pre(total, f, self.fmt)

    def combine(self, products: list[Value], env: dict[str, Value]) -> Value:
        """The re-quantized result from the terms' (un-negated) products."""
        return self.combine_ovf(products, env)[0]

    def combine_ovf(self, products: list[Value], env: dict[str, Value]) -> tuple[Value, Value]:
        """(re-quantized result, overflowed) from the terms' (un-negated) products."""
        add = self.add.value(env) if self.add is not None else None
        return rq_post(self.presum(products, add), self.fmt)

    def value(self, env: dict[str, Value]) -> Value:
        """The operation with its own multipliers (the pipelined core)."""
        prods = []
        for t in self.terms:
            a, b = t.operands(env)
            prods.append(a if t.b == ONE else a * b)
        return self.combine(prods, env)


def code_shape(fmt: Format):
    """The shape of a format's codes in the cores: signed, one more bit for unsigned formats."""
    return signed(fmt.word + (0 if fmt.signed else 1))


def rq(x: Value, f_in: int, fmt: Format) -> Value:
    """``fixed.requantize`` in logic: ``x`` (``f_in`` fraction bits) cast to ``fmt``'s codes."""
    return rq_post(rq_pre(x, f_in, fmt), fmt)[0]


def rq_ovf(x: Value, f_in: int, fmt: Format) -> tuple[Value, Value]:
    """:func:`rq` and its overflow flag (the value left the format's range: saturated or wrapped)."""
    return rq_post(rq_pre(x, f_in, fmt), fmt)


def rq_pre(x: Value, f_in: int, fmt: Format) -> Value:
    """The first half of :func:`rq`: rounding and shifting to ``fmt``'s fraction bits (signed)."""
    if not x.shape().signed:
        x = Cat(x, Const(0, 1)).as_signed()
    shift = f_in - fmt.frac
    if shift > 0:
        x = (x + (1 << (shift - 1))) >> shift if fmt.quant == "RND" else x >> shift
    elif shift < 0:
        x = x << -shift
    return x


def rq_post(x: Value, fmt: Format) -> tuple[Value, Value]:
    """The second half of :func:`rq`: the overflow test and SAT clamp or WRAP; (codes, overflowed)."""
    lo, hi = fmt.min_code, fmt.max_code
    over = (x < lo) | (x > hi)
    if fmt.overflow == "SAT":
        x = Mux(x < lo, lo, Mux(x > hi, hi, x))
    bits = x[: fmt.word]
    return (bits.as_signed() if fmt.signed else Cat(bits, Const(0, 1)).as_signed()), over


@dataclass(frozen=True)
class SearchOps:
    """The search's operations for one set of ROMs."""

    rotation: tuple[Op, ...]  # rotated normal nru, nrv from the prior normal nu, nv and the ROM's cos, sin
    base: tuple[Op, ...]  # base point bu, bv from the centre cu, cv, the offset ROM and the rotated normal
    point: tuple[tuple[Op, ...], ...]  # per grid point, in dependency stages: pu, pv, [distortion], iu, iv
    address_from: tuple[str, str]  # the pixel coordinates the address is rounded from


def search_ops(roms: Roms) -> SearchOps:
    """The operations of ``fast.run_kernel``'s search loop and ``fast._distort``, in their order."""
    d = roms.design
    f = {s: d[s].frac for s in ("coord", "normal", "rot_trig", "inv_focal", "norm", "kcoef", "poly", "focal", "r2")}
    coord, normal, norm, poly = d["coord"], d["normal"], d["norm"], d["poly"]
    fc, fnl = f["coord"], f["normal"]
    cos, sin = Src(f["rot_trig"], "cos"), Src(f["rot_trig"], "sin")
    nu, nv = Src(fnl, "nu"), Src(fnl, "nv")
    nru, nrv = Src(fnl, "nru"), Src(fnl, "nrv")
    rotation = (
        Op("nru", normal, (Term(cos, nu), Term(sin, nv, neg=True))),
        Op("nrv", normal, (Term(sin, nu), Term(cos, nv))),
    )
    off = Src(fc, "offset")
    base = (
        Op("bu", coord, (Term(off, nrv),), add=Src(fc, "cu")),
        Op("bv", coord, (Term(off, nru, neg=True),), add=Src(fc, "cv")),
    )
    shift = Src(fc, "shift")
    stages: list[tuple[Op, ...]] = [
        (Op("pu", coord, (Term(shift, nru),), add=Src(fc, "bu")),
         Op("pv", coord, (Term(shift, nrv),), add=Src(fc, "bv"))),
    ]  # fmt: skip
    address_from = ("pu", "pv")
    if roms.spec.distort:
        c = roms_consts(roms)
        cx, cy = Src(fc, const=c["cx"]), Src(fc, const=c["cy"])
        fn, fp, fr2 = f["norm"], f["poly"], f["r2"]
        x, y, r2 = Src(fn, "x"), Src(fn, "y"), Src(fr2, "r2")
        stages += [
            (Op("x", norm, (Term(Src(fc, "pu"), Src(f["inv_focal"], const=c["ifx"]), a_sub=cx),)),
             Op("y", norm, (Term(Src(fc, "pv"), Src(f["inv_focal"], const=c["ify"]), a_sub=cy),))),
            (Op("r2", d["r2"], (Term(x, x), Term(y, y))),),
            (Op("p1", poly, (Term(Src(f["kcoef"], const=c["k2"]), r2),)),),
            (Op("p2", poly, (Term(Src(fp, "p1"), ONE),), add=Src(f["kcoef"], const=c["k1"])),),
            (Op("p3", poly, (Term(Src(fp, "p2"), r2),)),),
            (Op("p4", poly, (Term(Src(fp, "p3"), ONE),), add=Src(fp, const=c["one"])),),
            (Op("xd", norm, (Term(x, Src(fp, "p4")),)), Op("yd", norm, (Term(y, Src(fp, "p4")),))),
            (Op("du", coord, (Term(Src(fn, "xd"), Src(f["focal"], const=c["fx"])),), add=cx),
             Op("dv", coord, (Term(Src(fn, "yd"), Src(f["focal"], const=c["fy"])),), add=cy)),
        ]  # fmt: skip
        address_from = ("du", "dv")
    return SearchOps(rotation, base, tuple(stages), address_from)


def roms_consts(roms: Roms) -> dict[str, int]:
    """The scalar constants the search reads, by name (codes of their formats, as ``fast.pack_consts``)."""
    c = fast.pack_consts(roms)
    names = {"cx": fast.C_CX, "cy": fast.C_CY, "ifx": fast.C_IFX, "ify": fast.C_IFY, "k1": fast.C_K1,
             "k2": fast.C_K2, "one": fast.C_ONE, "fx": fast.C_FX, "fy": fast.C_FY, "bu0": fast.C_BU0,
             "bu1": fast.C_BU1, "bv0": fast.C_BV0, "bv1": fast.C_BV1, "w": fast.C_W, "h": fast.C_H,
             "min_pairs": fast.C_MIN_PAIRS, "gap": fast.C_GAP}  # fmt: skip
    return {k: int(c[i]) for k, i in names.items()}
