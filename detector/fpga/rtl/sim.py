"""Run a search core on one frame in Amaranth's simulator, with the frame in a simulated memory."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from amaranth.hdl import Elaboratable, Module, unsigned
from amaranth.lib.memory import Memory
from amaranth.sim import Simulator
from horizon_bench.detector.fpga.roms import Roms
from horizon_bench.detector.fpga.rtl.core import CoreParams, SearchCore, geometry


@dataclass
class SimResult:
    """What the simulated core produced for one frame."""

    cycles: int  # clock cycles from the start pulse to done
    best: tuple[int, int, int, int] | None  # rotation, candidate, acc, count; None without a winner
    acc: np.ndarray  # (R, Q) every candidate's final sum (acc codes), from the debug stream
    count: np.ndarray  # (R, Q) pair counts
    seen: np.ndarray  # (R, Q) bool: the candidate was reported (each exactly once)
    overflows: dict[str, int]  # the core's overflow counters at ``done``, per signal


class _Top(Elaboratable):
    """The core and a frame memory (row stride a power of two, one read port per lane)."""

    def __init__(self, core: SearchCore, img: np.ndarray) -> None:
        self.core = core
        g = core.g
        stride = 1 << g["ubits"]
        frame = np.zeros((1 << g["vbits"], stride), np.int64)
        frame[: img.shape[0], : img.shape[1]] = img
        self.frame = [int(v) for v in frame.ravel()]

    def elaborate(self, platform) -> Module:
        m = Module()
        m.submodules.core = core = self.core
        mem = Memory(shape=unsigned(16), depth=len(self.frame), init=self.frame)
        m.submodules.frame = mem
        for addr, data in zip(core.pix_addr, core.pix_data, strict=True):
            port = mem.read_port()
            m.d.comb += [port.addr.eq(addr), data.eq(port.data)]
        return m


def simulate(roms: Roms, params: CoreParams, img: np.ndarray, prior: tuple[int, int, int, int],
             max_cycles: int = 2_000_000) -> SimResult:  # fmt: skip
    """Simulate one frame; ``prior`` is the emulation's centre (coord codes) and normal (normal codes)."""
    if img.ndim != 2 or img.shape != (roms.camera.height, roms.camera.width):
        raise ValueError(f"image {img.shape} does not match the camera")
    core = SearchCore(roms, dataclasses.replace(params, debug=True))
    g = geometry(roms)
    acc = np.zeros((g["R"], g["Q"]), np.int64)
    cnt = np.zeros_like(acc)
    seen = np.zeros(acc.shape, bool)
    out: dict = {}
    sim = Simulator(_Top(core, img))
    sim.add_clock(1e-8)

    async def bench(ctx):
        for sig, v in zip((core.cu, core.cv, core.nu, core.nv), prior, strict=True):
            ctx.set(sig, int(v))
        ctx.set(core.start, 1)
        await ctx.tick()
        ctx.set(core.start, 0)
        cycles = 1
        while not ctx.get(core.done):
            for c in core.cand:
                if ctx.get(c["valid"]):
                    r, q = ctx.get(c["r"]), ctx.get(c["q"])
                    if r < g["R"]:
                        if seen[r, q]:
                            raise AssertionError(f"candidate ({r}, {q}) reported twice")
                        seen[r, q] = True
                        acc[r, q], cnt[r, q] = ctx.get(c["acc"]), ctx.get(c["cnt"])
            await ctx.tick()
            cycles += 1
            if cycles > max_cycles:
                raise RuntimeError(f"the core did not finish in {max_cycles} cycles")
        out["cycles"] = cycles
        out["overflows"] = {sig: int(ctx.get(ctr)) for sig, ctr in core.ovf.items()}
        if ctx.get(core.best_has):
            out["best"] = (ctx.get(core.best_r), ctx.get(core.best_q), ctx.get(core.best_acc), ctx.get(core.best_cnt))

    sim.add_testbench(bench)
    sim.run()
    return SimResult(out["cycles"], out.get("best"), acc, cnt, seen, out["overflows"])
