"""The search core in Amaranth: two strategies built from the same operations (``ops.search_ops``).

Both cores take the prior's centre ``cu, cv`` (coord codes) and normal ``nu, nv`` (normal codes),
read pixels from an external frame memory (one read port per lane, address ``v * stride + u`` with a
power-of-two ``stride``, data one cycle later) and return the winning candidate (rotation, candidate
index, acc code, pair count), as ``fast.run_kernel``'s search does, bit for bit, and per signal the
number of re-quantizations that overflowed (saturating counters, the emulation's ``ovf_<signal>``).

- ``speed``: a pipeline issuing one grid point (one base point shifted along the rotated normal; its
  pixel serves two candidates, as the H point of one and the L point of another) per cycle per lane;
  ``lanes`` rotations run side by side, each with its own multipliers and accumulator memory. Every
  operation takes three registered stages (products, aligned and rounded sum, overflow clamp), the
  ROMs and the frame address are registered, the accumulator's read-modify-write spans three
  stages and the running best two (a forwarded compare), so no path holds more than one multiplier
  or one carry chain. The next sample's base point is computed while the current one issues.
- ``area``: one multiplier time-multiplexed over every product, one product per cycle.

Per candidate the sums accumulate in a small memory (read-modify-write, one candidate per grid
point); a lane keeps its rotation's first best candidate, and the rotations' bests are merged in
rotation order, which equals ``fast``'s running best over (rotation, candidate) since acc / count
is compared by exact cross-multiplication (counts >= 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from amaranth.hdl import Array, Cat, Const, Elaboratable, Module, Mux, Signal, Value, signed, unsigned
from amaranth.lib.memory import Memory
from horizon_bench.detector.fpga.roms import Roms
from horizon_bench.detector.fpga.rtl.ops import ONE, Op, code_shape, roms_consts, rq_ovf, rq_post, rq_pre, search_ops

STRATEGIES = ("speed", "area")
SPLITS = ("rotations", "samples")  # what the speed core's lanes run side by side
LANE_LATENCY = 5  # cycles from a pixel's arrival to its lane best: delay line, acc read, acc write, 2 compare
OP_STAGES = 3  # speed core: products, sum, clamp
BASE_LATENCY = 1 + OP_STAGES  # speed core: offset ROM register, then the base point's operation
OVF_BITS = 24  # overflow counters saturate at 2^24 - 1


@dataclass(frozen=True)
class CoreParams:
    """What a core is generated from besides its ROMs: the strategy, the lanes and what they split
    (speed only): ``rotations`` (lane k runs rotation k of each group) or ``samples`` (lane k the
    k-th sample point of each group of one candidate line, summed in sample order)."""

    strategy: str = "speed"
    lanes: int = 1
    debug: bool = False  # expose every candidate's final sum as a stream (simulation)
    split: str = "rotations"

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy {self.strategy!r}: must be one of {', '.join(STRATEGIES)}")
        if self.lanes < 1 or (self.strategy == "area" and self.lanes != 1):
            raise ValueError(f"lanes {self.lanes}: must be >= 1 (speed) or 1 (area)")
        if self.split not in SPLITS:
            raise ValueError(f"split {self.split!r}: must be one of {', '.join(SPLITS)}")

    @property
    def rotation_lanes(self) -> int:
        """Rotations side by side (one accumulate-and-best unit each)."""
        return self.lanes if self.split == "rotations" else 1

    @property
    def fronts(self) -> int:
        """Sample points side by side per accumulate-and-best unit."""
        return 1 if self.split == "rotations" else self.lanes


def _rom(values) -> Array:
    """A small ROM of constant codes (a multiplexer; the ROMs have tens of words)."""
    return Array(Const(int(v), signed(max(int(abs(v)).bit_length() + 1, 2))) for v in values)


def _op_cycles(op: Op) -> int:
    return len(op.terms)


def geometry(roms: Roms) -> dict[str, int]:
    """Loop sizes: rotations R, samples S, grid points G, candidates Q, gap 2g, stride bits."""
    g2 = 2 * roms.spec.gap_steps
    n_grid = int(roms.shifts.shape[0])
    cam = roms.camera
    return {"R": int(roms.rot_cos.shape[0]), "S": int(roms.offsets.shape[0]), "G": n_grid, "Q": n_grid - g2,
            "gap2": g2, "ubits": max(1, math.ceil(math.log2(cam.width))),
            "vbits": max(1, math.ceil(math.log2(cam.height)))}  # fmt: skip


def search_signals(roms: Roms) -> tuple[str, ...]:
    """The design's signals the search re-quantizes (the core's overflow counters), in a fixed order."""
    ops = search_ops(roms)
    names = [op.signal for op in (*ops.rotation, *ops.base, *(op for st in ops.point for op in st))]
    return tuple(dict.fromkeys([*names, "address", "diff", "acc"]))


def point_cycles(roms: Roms) -> int:
    """Cycles per grid point of the area core: one per product term, one per sum, one address cycle."""
    return sum(_op_cycles(op) for stage in search_ops(roms).point for op in stage) + 1


def speed_drain(roms: Roms, fronts: int = 1) -> int:
    """Cycles of the speed core from its last issued grid point to its lanes' final best: the ROM
    register, every dependency stage's three, the address register, the memory, and the lane
    (two more per extra sample front)."""
    return 1 + OP_STAGES * len(search_ops(roms).point) + 2 + LANE_LATENCY - 1 + 2 * (fronts - 1)


def cycles_per_frame(roms: Roms, params: CoreParams) -> int:
    """The exact cycle count from ``start`` to ``done`` (the tests check it against simulation).

    speed: ``ceil(R / Lr) * (4 + 4 + ceil(S / Ls) * G + drain + 2 Lr) + 2`` with ``Lr`` rotation
    lanes, ``Ls`` sample lanes (one of them is 1) and ``drain`` from :func:`speed_drain`;
    area: ``R * (rot + S * (base + G * P) + 5 + 2) + 2`` with ``P`` from :func:`point_cycles`."""
    g = geometry(roms)
    ops = search_ops(roms)
    if params.strategy == "speed":
        rl, groups = params.rotation_lanes, math.ceil(g["S"] / params.fronts)
        drain = speed_drain(roms, params.fronts)
        return math.ceil(g["R"] / rl) * (1 + OP_STAGES + BASE_LATENCY + groups * g["G"] + drain + 2 * rl) + 2
    rot = sum(_op_cycles(op) for op in ops.rotation)
    base = sum(_op_cycles(op) for op in ops.base)
    return g["R"] * (rot + g["S"] * (base + g["G"] * point_cycles(roms)) + LANE_LATENCY + 2) + 2


def _delay(m: Module, v: Value, n: int, name: str) -> Value:
    """``v`` registered ``n`` times."""
    for k in range(n):
        r = Signal(v.shape(), name=f"{name}_d{k}")
        m.d.sync += r.eq(v)
        v = r
    return v


def _pipe_op(m: Module, op: Op, env: dict[str, Value], name: str) -> tuple[Signal, Signal]:
    """One operation in three registered stages (products; aligned, rounded sum; overflow clamp),
    free-running on ``env``; returns (result, overflowed), valid ``OP_STAGES`` cycles after ``env``."""
    prods = []
    for t, term in enumerate(op.terms):
        a, b = term.operands(env)
        v = a if term.b == ONE else a * b
        r = Signal(v.shape(), name=f"{name}_p{t}")
        m.d.sync += r.eq(v)
        prods.append(r)
    add = None
    if op.add is not None:
        add = _delay(m, op.add.value(env), 1, f"{name}_add")
    pre = op.presum(prods, add)
    s = Signal(pre.shape(), name=f"{name}_s")
    m.d.sync += s.eq(pre)
    val, over = rq_post(s, op.fmt)
    out, ovf = Signal(code_shape(op.fmt), name=name), Signal(name=f"{name}_ovf")
    m.d.sync += [out.eq(val), ovf.eq(over)]
    return out, ovf


class _Lane:
    """One lane's accumulate-and-best unit: pixels in grid order -> per-candidate sums -> lane best.

    L0: the pixel pairs with the one 2g grid points back (same base point), the difference is
    re-quantized, the candidate's sum is read; L1: the aligned sum; L2: its clamp, written back (the
    same candidate is read again a line later, >= 3 cycles on); L3: the final sum of the last sample,
    multiplied against the lane best and against the candidate ahead of it; L4: the compare, using
    the candidate ahead when that one just became the best (so the loop holds one compare).

    With ``fronts`` > 1 (sample lanes) the unit takes that many samples' pixels of one grid point at
    once (front ``k`` the ``k``-th sample of the group) and adds their differences in sample order,
    one re-quantizing adder per front (sum, clamp: two stages each), as the emulation's sequential
    sum does; the write-back comes ``2 (fronts - 1)`` cycles later."""

    def __init__(self, m: Module, roms: Roms, name: str, flag, fronts: int = 1) -> None:
        d = roms.design
        g = geometry(roms)
        c = roms_consts(roms)
        self.acc_shape, self.cnt_shape = code_shape(d["acc"]), unsigned(max(1, g["S"].bit_length()))
        accw, cntw = self.acc_shape.width, self.cnt_shape.width
        sfx = [""] + [str(k) for k in range(1, fronts)]
        # Inputs, valid in the cycle the pixel arrives; ``active``: this lane's rotation (sample) exists.
        self.valid, self.first, self.last, self.inside = (Signal(name=f"{name}_{s}") for s in ("v", "f", "l", "in"))
        self.active = Signal(init=1, name=f"{name}_active")
        self.j = Signal(range(g["G"] + 1), name=f"{name}_j")
        self.pixel = Signal(16, name=f"{name}_pix")
        self.insides, self.pixels, self.actives = [self.inside], [self.pixel], [self.active]
        for k in range(1, fronts):
            self.insides.append(Signal(name=f"{name}_in{k}"))
            self.pixels.append(Signal(16, name=f"{name}_pix{k}"))
            self.actives.append(Signal(init=1, name=f"{name}_active{k}"))
        self.has, self.bq = Signal(name=f"{name}_has"), Signal(range(g["Q"] + 1), name=f"{name}_bq")
        self.bacc, self.bcnt = Signal(self.acc_shape, name=f"{name}_bacc"), Signal(self.cnt_shape, name=f"{name}_bcnt")
        self.clear = Signal(name=f"{name}_clear")
        mem = Memory(shape=unsigned(accw + cntw), depth=max(2, g["Q"]), init=[])
        m.submodules[f"{name}_mem"] = mem
        rd, wr = mem.read_port(), mem.write_port()
        # L0
        g2 = g["gap2"]
        q = (self.j - g2)[: len(self.bq)]
        cand = self.valid & (self.j >= g2)
        pairs, dds = [], []
        for k in range(fronts):
            dl_in = [Signal(name=f"{name}_dli{sfx[k]}{n}") for n in range(g2)]
            dl_px = [Signal(16, name=f"{name}_dlp{sfx[k]}{n}") for n in range(g2)]
            with m.If(self.valid):
                m.d.sync += [dl_in[0].eq(self.insides[k]), dl_px[0].eq(self.pixels[k])]
                m.d.sync += [dl_in[n].eq(dl_in[n - 1]) for n in range(1, g2)]
                m.d.sync += [dl_px[n].eq(dl_px[n - 1]) for n in range(1, g2)]
            sky = Cat(dl_px[g2 - 1], Const(0, 1)).as_signed()
            ground = Cat(self.pixels[k], Const(0, 1)).as_signed()
            dd, dd_ovf = rq_ovf(sky - ground, 0, d["diff"])
            pair = dl_in[g2 - 1] & self.insides[k]
            flag("diff", cand & pair & self.actives[k] & dd_ovf)
            pairs.append(pair)
            dds.append(dd)
        s1 = {k: Signal(s, name=f"{name}_s1{k}") for k, s in
              (("cand", 1), ("q", len(self.bq)), ("pair", 1), ("first", 1), ("last", 1))}  # fmt: skip
        s1["dd"] = Signal(code_shape(d["diff"]), name=f"{name}_s1dd")
        m.d.comb += rd.addr.eq(q)
        m.d.sync += [s1["cand"].eq(cand), s1["q"].eq(q), s1["first"].eq(self.first), s1["last"].eq(self.last),
                     s1["pair"].eq(pairs[0]), s1["dd"].eq(dds[0])]  # fmt: skip
        more = []  # the other fronts' (pair, difference, active), registered like front 0's
        for k in range(1, fronts):
            pk, dk = Signal(name=f"{name}_s1pair{k}"), Signal(code_shape(d["diff"]), name=f"{name}_s1dd{k}")
            ak = Signal(name=f"{name}_s1act{k}")
            m.d.sync += [pk.eq(pairs[k]), dk.eq(dds[k]), ak.eq(self.actives[k])]
            more.append((pk, dk, ak))
        # L1: the candidate's sum and count so far (none at the first sample), plus this pair.
        old_acc = Mux(s1["first"], 0, rd.data[:accw].as_signed())
        old_cnt = Mux(s1["first"], 0, rd.data[accw:])
        fa, fd = d["acc"].frac, d["diff"].frac
        f = max(fa, fd)
        pre = rq_pre((old_acc << (f - fa)) + (s1["dd"] << (f - fd)), f, d["acc"])
        s2 = {k: Signal(s1[k].shape(), name=f"{name}_s2{k}") for k in ("cand", "q", "pair", "last")}
        s2["old"] = Signal(self.acc_shape, name=f"{name}_s2old")
        s2["pre"] = Signal(pre.shape(), name=f"{name}_s2pre")
        s2["cnt"] = Signal(self.cnt_shape, name=f"{name}_s2cnt")
        s2["active"] = Signal(name=f"{name}_s2act")
        new_cnt = old_cnt + s1["pair"]
        for pk, _, _ in more:
            new_cnt = new_cnt + pk
        m.d.sync += [s2[k].eq(s1[k]) for k in ("cand", "q", "pair", "last")]
        m.d.sync += [s2["old"].eq(old_acc), s2["pre"].eq(pre), s2["cnt"].eq(new_cnt[:cntw]),
                     s2["active"].eq(_delay(m, self.active, 1, f"{name}_act"))]  # fmt: skip
        # L2: clamp (and, with more fronts, the next front's sum and clamp, two stages each); write back.
        added, acc_ovf = rq_post(s2["pre"], d["acc"])
        new_acc = Mux(s2["pair"], added, s2["old"])
        flag("acc", s2["cand"] & s2["pair"] & s2["active"] & acc_ovf)
        tags = {k: s2[k] for k in ("cand", "q", "last", "cnt")}
        for k, (pk, dk, ak) in enumerate(more, start=1):
            # Stage A: the running sum registered with this front's (delayed) pair and difference.
            dl = 2 * k  # front k's s1 registers to this stage
            pk, dk, ak = (_delay(m, v, dl, f"{name}_f{k}{n}") for v, n in ((pk, "p"), (dk, "d"), (ak, "a")))
            run = Signal(self.acc_shape, name=f"{name}_run{k}")
            m.d.sync += run.eq(new_acc)
            tags = {n: _delay(m, v, 1, f"{name}_t{k}a{n}") for n, v in tags.items()}
            pre_k = rq_pre((run << (f - fa)) + (dk << (f - fd)), f, d["acc"])
            # Stage B: the clamp.
            pre_r = Signal(pre_k.shape(), name=f"{name}_pre{k}")
            run_r = Signal(self.acc_shape, name=f"{name}_runb{k}")
            m.d.sync += [pre_r.eq(pre_k), run_r.eq(run)]
            pk, ak = _delay(m, pk, 1, f"{name}_f{k}pb"), _delay(m, ak, 1, f"{name}_f{k}ab")
            tags = {n: _delay(m, v, 1, f"{name}_t{k}b{n}") for n, v in tags.items()}
            added, acc_ovf = rq_post(pre_r, d["acc"])
            new_acc = Mux(pk, added, run_r)
            flag("acc", tags["cand"] & pk & ak & acc_ovf)
        m.d.comb += [wr.addr.eq(tags["q"]), wr.data.eq(Cat(new_acc[:accw], tags["cnt"])), wr.en.eq(tags["cand"])]
        self.fin = Signal(name=f"{name}_fin")
        self.fq = Signal(len(self.bq), name=f"{name}_fq")
        self.facc, self.fcnt = Signal(self.acc_shape, name=f"{name}_facc"), Signal(self.cnt_shape, name=f"{name}_fcnt")
        m.d.sync += [self.fin.eq(tags["cand"] & tags["last"]), self.fq.eq(tags["q"]), self.facc.eq(new_acc),
                     self.fcnt.eq(tags["cnt"])]  # fmt: skip
        # L3: products against the lane best and against the candidate ahead (y, in L4).
        y = {k: Signal(v.shape(), name=f"{name}_y{k}") for k, v in
             (("ok", self.fin), ("q", self.fq), ("acc", self.facc), ("cnt", self.fcnt))}  # fmt: skip
        prods = {"xb": self.facc * self.bcnt, "bx": self.bacc * self.fcnt, "xy": self.facc * y["cnt"],
                 "yx": y["acc"] * self.fcnt}  # fmt: skip
        pr = {k: Signal(v.shape(), name=f"{name}_pr{k}") for k, v in prods.items()}
        m.d.sync += [pr[k].eq(v) for k, v in prods.items()]
        m.d.sync += [y["ok"].eq(self.fin & (self.fcnt >= c["min_pairs"])), y["q"].eq(self.fq),
                     y["acc"].eq(self.facc), y["cnt"].eq(self.fcnt)]  # fmt: skip
        # L4: the decision; ``took``: y became the best (the next candidate's compare with the best is stale).
        took = Signal(name=f"{name}_took")
        beat = Mux(took, pr["xy"] > pr["yx"], ~self.has | (pr["xb"] > pr["bx"]))
        take = y["ok"] & beat
        with m.If(self.clear):
            m.d.sync += [self.has.eq(0), took.eq(0)]
        with m.Else():
            m.d.sync += took.eq(take)
            with m.If(take):
                m.d.sync += [self.has.eq(1), self.bq.eq(y["q"]), self.bacc.eq(y["acc"]), self.bcnt.eq(y["cnt"])]


class SearchCore(Elaboratable):
    """The search core for one set of ROMs; ports are attributes (see the module docstring)."""

    def __init__(self, roms: Roms, params: CoreParams) -> None:
        if roms.spec.min_pairs < 1:
            raise ValueError("the core needs min_pairs >= 1 (the merge relies on counts >= 1)")
        self.roms, self.params = roms, params
        d, g = roms.design, geometry(roms)
        if params.strategy == "speed" and g["G"] <= BASE_LATENCY:
            raise ValueError(f"grid points {g['G']}: the speed core needs > {BASE_LATENCY} (a wider shift range)")
        if g["G"] < 2 * params.fronts + 1:
            most = (g["G"] - 1) // 2
            raise ValueError(f"lanes {params.lanes}: sample lanes must be at most (grid points - 1) / 2 = {most}")
        self.g = g
        lanes = params.lanes
        self.start = Signal()
        self.cu, self.cv = Signal(code_shape(d["coord"])), Signal(code_shape(d["coord"]))
        self.nu, self.nv = Signal(code_shape(d["normal"])), Signal(code_shape(d["normal"]))
        self.pix_addr = [Signal(g["ubits"] + g["vbits"], name=f"pix_addr{k}") for k in range(lanes)]
        self.pix_data = [Signal(16, name=f"pix_data{k}") for k in range(lanes)]
        self.done = Signal()
        self.best_has = Signal()
        self.best_r, self.best_q = Signal(range(g["R"] + 1)), Signal(range(g["Q"] + 1))
        self.best_acc = Signal(code_shape(d["acc"]))
        self.best_cnt = Signal(unsigned(max(1, g["S"].bit_length())))
        # Overflows per signal since ``start`` (saturating).
        self.ovf = {sig: Signal(OVF_BITS, name=f"ovf_{sig}") for sig in search_signals(roms)}
        self._flags: dict[str, list[Value]] = {sig: [] for sig in self.ovf}
        # Debug stream: every candidate's final sum, per lane, with its rotation.
        self.cand = [
            {"valid": Signal(name=f"cand_valid{k}"), "r": Signal(range(g["R"] + lanes), name=f"cand_r{k}"),
             "q": Signal(range(g["Q"] + 1), name=f"cand_q{k}"),
             "acc": Signal(code_shape(d["acc"]), name=f"cand_acc{k}"),
             "cnt": Signal(self.best_cnt.shape(), name=f"cand_cnt{k}")}
            for k in range(params.rotation_lanes)
        ]  # fmt: skip

    def ports(self) -> list[Signal]:
        """Top-level ports (the debug stream only when ``debug``)."""
        ps = [self.start, self.cu, self.cv, self.nu, self.nv, *self.pix_addr, *self.pix_data, self.done,
              self.best_has, self.best_r, self.best_q, self.best_acc, self.best_cnt, *self.ovf.values()]  # fmt: skip
        if self.params.debug:
            ps += [s for c in self.cand for s in c.values()]
        return ps

    # Shared pieces ------------------------------------------------------------------------------

    def _flag(self, signal: str, cond: Value) -> None:
        """One re-quantization of ``signal`` overflowed in this cycle when ``cond``."""
        self._flags[signal].append(cond)

    def _counters(self, m: Module) -> None:
        top = (1 << OVF_BITS) - 1
        for sig, ctr in self.ovf.items():
            flags = self._flags[sig]
            if not flags:
                continue
            inc = sum(Cat(f, Const(0, 1)).as_unsigned() for f in flags) if len(flags) > 1 else flags[0]
            total = ctr + inc
            with m.If(self.start & ~self.busy):
                m.d.sync += ctr.eq(0)
            with m.Else():
                m.d.sync += ctr.eq(Mux(total > top, top, total))

    def _box(self, env: dict[str, Value]) -> Value:
        """The emulation's ``ok``: the undistorted point lies in the search box."""
        c = roms_consts(self.roms)
        pu, pv = env["pu"], env["pv"]
        return (pu >= c["bu0"]) & (pu <= c["bu1"]) & (pv >= c["bv0"]) & (pv <= c["bv1"])

    def _address(self, env: dict[str, Value], ok: Value, count: Value) -> tuple[Value, Value]:
        """Round the pixel coordinates and test the frame: (address, inside); counts the address's
        overflows when ``count`` (the emulation rounds only points in the search box)."""
        roms, d, c, g = self.roms, self.roms.design, roms_consts(self.roms), self.g
        ops = search_ops(roms)
        fc = d["coord"].frac
        iu, ou = rq_ovf(env[ops.address_from[0]], fc, d["address"])
        iv, ov = rq_ovf(env[ops.address_from[1]], fc, d["address"])
        self._flag("address", count & ok & ou)
        self._flag("address", count & ok & ov)
        inside = ok & (iu >= 0) & (iu < c["w"]) & (iv >= 0) & (iv < c["h"])
        return Cat(iu[: g["ubits"]], iv[: g["vbits"]]), inside

    def _merge(self, m: Module, lanes: list[_Lane], step: Value, base_r: Value) -> None:
        """Fold the lanes' rotation bests into the frame's best (rotation order, first maximum):
        lane ``step // 2``; products at even steps, the compare at odd ones."""
        k = step >> 1
        sel = {n: Array(getattr(ln, n) for ln in lanes)[k] for n in ("has", "bq", "bacc", "bcnt")}
        p1 = Signal(signed(len(sel["bacc"]) + len(self.best_cnt) + 1))
        p2 = Signal.like(p1)
        with m.If(~step[0]):
            m.d.sync += [p1.eq(sel["bacc"] * self.best_cnt), p2.eq(self.best_acc * sel["bcnt"])]
        r = base_r + k
        better = ~self.best_has | (p1 > p2)
        with m.If(step[0] & sel["has"] & (r < self.g["R"]) & better):
            m.d.sync += [self.best_has.eq(1), self.best_r.eq(r), self.best_q.eq(sel["bq"]),
                         self.best_acc.eq(sel["bacc"]), self.best_cnt.eq(sel["bcnt"])]  # fmt: skip

    def _debug(self, m: Module, lanes: list[_Lane], r_of) -> None:
        for k, ln in enumerate(lanes):
            c = self.cand[k]
            m.d.comb += [c["valid"].eq(ln.fin), c["r"].eq(r_of(k)), c["q"].eq(ln.fq), c["acc"].eq(ln.facc),
                         c["cnt"].eq(ln.fcnt)]  # fmt: skip

    def elaborate(self, platform) -> Module:
        m = Module()
        self._flags = {sig: [] for sig in self.ovf}
        self.busy = Signal()
        if self.params.strategy == "speed":
            self._speed(m)
        else:
            self._area(m)
        self._counters(m)
        return m

    # Speed: a pipeline per lane ---------------------------------------------------------------

    def _speed(self, m: Module) -> None:
        roms, g, L = self.roms, self.g, self.params.lanes
        by_sample = self.params.split == "samples"
        RL, F = self.params.rotation_lanes, self.params.fronts
        NI = math.ceil(g["S"] / F)  # sample groups per rotation
        ops = search_ops(roms)
        lanes = [_Lane(m, roms, f"lane{k}", self._flag, F) for k in range(RL)]
        cos, sin = _rom(roms.rot_cos), _rom(roms.rot_sin)
        offs, shifts = _rom(roms.offsets), _rom(roms.shifts)
        base_r = Signal(range(g["R"] + RL + 1))
        i = Signal(range(NI + 1))
        bidx = Signal(range(NI + 2))  # the sample (group) whose base points are being computed
        j = Signal(range(g["G"] + 1))
        count = Signal(range(max(speed_drain(roms, F), 2 * RL, BASE_LATENCY + 1) + 2))
        issue, latch, rot_done = Signal(), Signal(), Signal()
        # Free-running per-lane rotation and base-point pipelines; their inputs hold still while used.
        regs, nxt, rots = [], [], []
        for k in range(L):
            r = base_r + (0 if by_sample else k)
            if k < RL:
                rom = {"cos": Signal(cos[r].shape(), name=f"cos{k}"), "sin": Signal(sin[r].shape(), name=f"sin{k}")}
                m.d.sync += [rom["cos"].eq(cos[r]), rom["sin"].eq(sin[r])]
                env = {**rom, "nu": self.nu, "nv": self.nv}
                rg, nx = {}, {}
                for op in ops.rotation:
                    rg[op.dst], ovf = _pipe_op(m, op, env, f"{op.dst}{k}")
                    self._flag(op.signal, rot_done & (r < g["R"]) & ovf)
                rots.append(rg)
            else:
                rg, nx = dict(rots[0]), {}
            sidx = bidx * L + k if by_sample else bidx
            exists = (r < g["R"]) & (sidx < g["S"]) if by_sample else r < g["R"]
            off = Signal(offs[sidx].shape(), name=f"off{k}")
            m.d.sync += off.eq(offs[sidx])
            env = {"offset": off, "cu": self.cu, "cv": self.cv, **rg}
            for op in ops.base:
                nx[op.dst], ovf = _pipe_op(m, op, env, f"n{op.dst}{k}")
                rg[op.dst] = Signal(code_shape(op.fmt), name=f"{op.dst}{k}")
                self._flag(op.signal, latch & exists & ovf)
                with m.If(latch):
                    m.d.sync += rg[op.dst].eq(nx[op.dst])
            regs.append(rg)
            nxt.append(nx)
        with m.FSM():
            with m.State("IDLE"):
                with m.If(self.start):
                    m.d.sync += [self.best_has.eq(0), base_r.eq(0), self.done.eq(0), count.eq(0)]
                    m.next = "ROT"
            with m.State("ROT"):
                m.d.comb += [self.busy.eq(1), *(ln.clear.eq(1) for ln in lanes)]
                m.d.sync += [count.eq(count + 1), bidx.eq(0)]
                with m.If(count == 1 + OP_STAGES - 1):
                    m.d.sync += count.eq(0)
                    m.next = "BASE"
            with m.State("BASE"):
                m.d.comb += [self.busy.eq(1), rot_done.eq(count == 0)]
                m.d.sync += count.eq(count + 1)
                with m.If(count == BASE_LATENCY - 1):
                    m.d.comb += latch.eq(1)
                    m.d.sync += [count.eq(0), i.eq(0), j.eq(0), bidx.eq(1)]
                    m.next = "ISSUE"
            with m.State("ISSUE"):
                m.d.comb += [self.busy.eq(1), issue.eq(1)]
                m.d.sync += j.eq(j + 1)
                with m.If(j == g["G"] - 1):
                    m.d.sync += j.eq(0)
                    with m.If(i == NI - 1):
                        m.d.sync += count.eq(0)
                        m.next = "DRAIN"
                    with m.Else():
                        m.d.comb += latch.eq(1)
                        m.d.sync += [i.eq(i + 1), bidx.eq(bidx + 1)]
            with m.State("DRAIN"):
                m.d.comb += self.busy.eq(1)
                m.d.sync += count.eq(count + 1)
                with m.If(count == speed_drain(roms, F) - 1):
                    m.d.sync += count.eq(0)
                    m.next = "MERGE"
            with m.State("MERGE"):
                m.d.comb += self.busy.eq(1)
                self._merge(m, lanes, count, base_r)
                m.d.sync += count.eq(count + 1)
                with m.If(count == 2 * RL - 1):
                    m.d.sync += count.eq(0)
                    with m.If(base_r + RL >= g["R"]):
                        m.next = "DONE"
                    with m.Else():
                        m.d.sync += base_r.eq(base_r + RL)
                        m.next = "ROT"
            with m.State("DONE"):
                m.d.comb += self.busy.eq(1)
                m.d.sync += self.done.eq(1)
                m.next = "IDLE"
        # The per-lane point pipeline: a register stage for the shift ROM and the line's base point,
        # then OP_STAGES per dependency stage of search_ops, then the address register.
        for k in range(L):
            env = {"valid": issue, "j": j, "first": i == 0, "last": i == NI - 1, "shift": shifts[j], **regs[k]}
            if by_sample:  # whether this lane's sample of the group exists travels with the point
                env["act"] = i * L + k < g["S"]
            env = {n: _delay(m, v, 1, f"{n}{k}_rom") for n, v in env.items()}
            keep = {"valid", "j", "first", "last", "ok", *ops.address_from, *(["act"] if by_sample else [])}
            for s, stage in enumerate(ops.point):
                later = set(keep)
                for st in ops.point[s + 1 :]:
                    for op in st:
                        later |= op.sources
                new, ovfs = {}, {}
                for op in stage:
                    new[op.dst], ovfs[op.dst] = _pipe_op(m, op, env, f"{op.dst}{k}")
                for n, v in env.items():
                    if n in later and n not in new:
                        new[n] = _delay(m, v, OP_STAGES, f"{n}{k}_s{s}")
                if s == 0:
                    new["ok"] = self._box(new)
                active = new["act"] if by_sample else base_r + k < g["R"]
                for op in stage:
                    gate = new["valid"] & active & (new["ok"] if s > 0 else 1)
                    self._flag(op.signal, gate & ovfs[op.dst])
                env = new
            active = env["act"] if by_sample else base_r + k < g["R"]
            addr, inside = self._address(env, env["ok"], env["valid"] & active)
            a = {"addr": addr, "valid": env["valid"], "j": env["j"], "first": env["first"], "last": env["last"],
                 "inside": inside}  # fmt: skip
            if by_sample:
                a["inside"], a["act"] = inside & active, active
            a = {n: _delay(m, v, 1, f"a{n}{k}") for n, v in a.items()}
            m.d.comb += self.pix_addr[k].eq(a["addr"])
            if by_sample:
                ln = lanes[0]
                if k == 0:
                    m.d.sync += [ln.valid.eq(a["valid"]), ln.j.eq(a["j"]), ln.first.eq(a["first"]),
                                 ln.last.eq(a["last"])]  # fmt: skip
                m.d.sync += [ln.insides[k].eq(a["inside"]), ln.actives[k].eq(a["act"])]
                m.d.comb += ln.pixels[k].eq(self.pix_data[k])
                continue
            ln = lanes[k]
            m.d.sync += [ln.valid.eq(a["valid"]), ln.j.eq(a["j"]), ln.first.eq(a["first"]), ln.last.eq(a["last"]),
                         ln.inside.eq(a["inside"]), ln.active.eq(active)]  # fmt: skip
            m.d.comb += ln.pixel.eq(self.pix_data[k])
        self._debug(m, lanes, lambda k: base_r + k)

    # Area: one multiplier, one product per cycle ------------------------------------------------

    def _area(self, m: Module) -> None:
        roms, g = self.roms, self.g
        ops = search_ops(roms)
        lane = _Lane(m, roms, "lane0", self._flag)
        cos, sin = _rom(roms.rot_cos), _rom(roms.rot_sin)
        offs, shifts = _rom(roms.offsets), _rom(roms.shifts)
        r = Signal(range(g["R"] + 1))
        i = Signal(range(g["S"] + 1))
        j = Signal(range(g["G"] + 1))
        point_ops = [op for stage in ops.point for op in stage]
        distortion_ops = {op.dst for stage in ops.point[1:] for op in stage}
        regs = {op.dst: Signal(code_shape(op.fmt), name=op.dst) for op in (*ops.rotation, *ops.base, *point_ops)}
        env = {**regs, "cos": cos[r], "sin": sin[r], "nu": self.nu, "nv": self.nv, "cu": self.cu, "cv": self.cv,
               "offset": offs[i], "shift": shifts[j]}  # fmt: skip
        ok = self._box(regs)
        # The one multiplier: its operands are the widest any product needs.
        terms = [t for op in (*ops.rotation, *ops.base, *point_ops) for t in op.terms if t.b != ONE]
        wa = max(t.operands(env)[0].shape().width for t in terms)
        wb = max(t.operands(env)[1].shape().width for t in terms)
        ma, mb = Signal(signed(wa)), Signal(signed(wb))
        prod = Signal(signed(wa + wb))
        m.d.comb += prod.eq(ma * mb)
        tmp = Signal(signed(wa + wb + 1))  # the first product of a two-term sum

        def program(op_list):
            """(op, term index) per cycle."""
            return [(op, t) for op in op_list for t in range(len(op.terms))]

        def run_step(op: Op, t: int) -> None:
            a, b = op.terms[t].operands(env)
            p = a if op.terms[t].b == ONE else prod
            if op.terms[t].b != ONE:
                m.d.comb += [ma.eq(a), mb.eq(b)]
            if t + 1 < len(op.terms):
                m.d.sync += tmp.eq(p)
            else:
                prods = ([tmp] if t else []) + [p]
                val, over = op.combine_ovf(prods, env)
                m.d.sync += regs[op.dst].eq(val)
                wrote = Signal(name=f"{op.dst}_wr")  # this cycle writes the operation's result
                m.d.comb += wrote.eq(1)
                self._flag(op.signal, wrote & over & (ok if op.dst in distortion_ops else 1))

        step = Signal(range(max(len(program(point_ops)), 4) + 2))
        count = Signal(range(LANE_LATENCY + 2))
        addr_cycle = Signal()
        with m.FSM():
            with m.State("IDLE"):
                with m.If(self.start):
                    m.d.sync += [self.best_has.eq(0), r.eq(0), step.eq(0), self.done.eq(0)]
                    m.next = "ROT"
            for phase, op_list, nxt in (("ROT", ops.rotation, "BASE"), ("BASE", ops.base, "POINT")):
                prog = program(op_list)
                with m.State(phase):
                    m.d.comb += self.busy.eq(1)
                    if phase == "ROT":
                        m.d.comb += lane.clear.eq(step == 0)
                    m.d.sync += step.eq(step + 1)
                    for s, (op, t) in enumerate(prog):
                        with m.If(step == s):
                            run_step(op, t)
                    with m.If(step == len(prog) - 1):
                        m.d.sync += step.eq(0)
                        if phase == "ROT":
                            m.d.sync += i.eq(0)
                        else:
                            m.d.sync += j.eq(0)
                        m.next = nxt
            prog = program(point_ops)
            with m.State("POINT"):
                m.d.comb += self.busy.eq(1)
                m.d.sync += step.eq(step + 1)
                for s, (op, t) in enumerate(prog):
                    with m.If(step == s):
                        run_step(op, t)
                with m.If(step == len(prog)):
                    m.d.comb += addr_cycle.eq(1)
                    m.d.sync += [step.eq(0), j.eq(j + 1)]
                    with m.If(j == g["G"] - 1):
                        with m.If(i == g["S"] - 1):
                            m.d.sync += count.eq(0)
                            m.next = "DRAIN"
                        with m.Else():
                            m.d.sync += i.eq(i + 1)
                            m.next = "BASE"
            with m.State("DRAIN"):
                m.d.comb += self.busy.eq(1)
                m.d.sync += count.eq(count + 1)
                with m.If(count == LANE_LATENCY - 1):
                    m.d.sync += count.eq(0)
                    m.next = "MERGE"
            with m.State("MERGE"):
                m.d.comb += self.busy.eq(1)
                self._merge(m, [lane], count, r)
                m.d.sync += count.eq(count + 1)
                with m.If(count == 1):
                    with m.If(r == g["R"] - 1):
                        m.next = "DONE"
                    with m.Else():
                        m.d.sync += r.eq(r + 1)
                        m.next = "ROT"
            with m.State("DONE"):
                m.d.comb += self.busy.eq(1)
                m.d.sync += self.done.eq(1)
                m.next = "IDLE"
        addr, inside = self._address(regs, ok, addr_cycle)
        m.d.comb += self.pix_addr[0].eq(addr)
        m.d.sync += [lane.valid.eq(addr_cycle), lane.j.eq(j), lane.first.eq(i == 0), lane.last.eq(i == g["S"] - 1),
                     lane.inside.eq(inside)]  # fmt: skip
        m.d.comb += lane.pixel.eq(self.pix_data[0])
        self._debug(m, [lane], lambda k: r)
