"""``bench fpga``: the search core in RTL beside the paper's Table 1 (Hiba et al. 2020).

Cycles per frame are simulated at a small search and scaled by the core's exact cycle formula
(which the simulation checks); the ECP5 85k clock comes from nextpnr, and LUT/FF/DSP/BRAM from
Yosys synth_xilinx for UltraScale+, cached under results/hardware/."""

from __future__ import annotations

from typing import Any

from horizon_bench.benchmark.machine import machine

# The RTL modules import amaranth (the hardware extra): this module is loaded by ``bench fpga`` alone.
from horizon_bench.detector.fpga.rtl import synth
from horizon_bench.detector.fpga.rtl.core import SPLITS, CoreParams, cycles_per_frame
from horizon_bench.detector.fpga.rtl.reference import candidate_sums
from horizon_bench.detector.fpga.rtl.sim import simulate
from horizon_bench.detector.fpga.rtl.table1 import CONFIGS, PAPER, Config, frame_ms, paper_roms, small_frames

SEARCH = "20 samples, +-15 deg / 1 deg, +-120 px / 5 px"  # the paper's search, as the result names it
TARGETS = ("xcup", "ecp5")  # Yosys for UltraScale+ (resources), nextpnr for a Lattice ECP5 85k (clock)


def fpga_table(synth_missing: bool) -> dict[str, Any]:
    """One column per configuration of Table 1: cycles (the 4-lane variants too), whether the
    small simulation is bit-identical to the emulation and to the formula, clock (MHz), ms per
    frame at our clock and at the paper's, resources, and the paper's figures; ``notes``: what
    is missing or failed. ``synth_missing`` synthesizes what the cache lacks (minutes each)."""
    cols, notes = [], []
    for k, c in enumerate(CONFIGS):
        cols.append(_column(k, c, synth_missing, notes))
    return {"machine": machine(), "camera": "1928x1208", "search": SEARCH, "configs": cols, "notes": notes}


def _column(k: int, c: Config, synth_missing: bool, notes: list[str]) -> dict[str, Any]:
    """Configuration ``c`` (the ``k``-th of Table 1); what is missing or failed goes to ``notes``."""
    roms_s, img, prior, _ = small_frames(c.distort, n=1)[0]
    sim = simulate(roms_s, c.params, img, prior)
    ref = candidate_sums(roms_s, img, prior)
    exact = bool((sim.acc == ref.acc).all() and (sim.count == ref.count).all() and sim.best == ref.best
                 and sim.overflows == {k: ref.overflows[k] for k in sim.overflows})  # fmt: skip
    roms = paper_roms(c.distort)
    col = {"config": c.label, "strategy": c.params.strategy, "lanes": c.params.lanes, "distortion": c.distort,
           "sim_cycles_small": sim.cycles, "formula_small": cycles_per_frame(roms_s, c.params),
           "bit_identical_small": exact, "cycles": cycles_per_frame(roms, c.params)}  # fmt: skip
    if c.params.strategy == "speed":  # the same datapath with 4 lanes over rotations or sample points
        col["cycles_4_lanes"] = {sp: cycles_per_frame(roms, CoreParams("speed", 4, split=sp)) for sp in SPLITS}
    for what in TARGETS:
        res = synth.cached(roms, c.params, what)
        if res is None and synth_missing:
            try:
                res = synth.synthesize(roms, c.params, what, cache_dir=synth.TABLE1_DIR)
            except synth.ToolMissing as exc:
                notes.append(str(exc))
            except RuntimeError as exc:
                notes.append(f"{c.label} {what}: {str(exc)[:200]}")
        if res is None:
            notes.append(f"{c.label}: no cached {what} result (run with --synth)")
        col[what] = res
    fmax = (col["ecp5"] or {}).get("fmax_mhz")
    if col["ecp5"] is not None and fmax is None:
        notes.append(f"{c.label}: did not place and route on ECP5-85k ({col['ecp5'].get('pnr_error', '')[:120]})")
    col["clock_mhz"] = fmax
    col["time_ms"] = frame_ms(col["cycles"], fmax) if fmax else None
    col["time_ms_at_paper_clock"] = frame_ms(col["cycles"], PAPER["clock_mhz"][k])
    col["paper"] = {key: vals[k] for key, vals in PAPER.items()}
    return col
