"""The hardware cost of one fixed-point configuration: cycles per frame from the core's exact cycle
formula, the clock (nextpnr's ECP5-85k result for this netlist if cached, else the paper's Table 1
clock for the matching strategy and distortion, said so), time per frame, and LUT/FF/DSP/BRAM from
a cached Yosys ``synth_xilinx -family xcup`` run (``None`` until synthesized, with the command that
does it). Nothing here synthesizes unless asked: a lookup costs one RTLIL generation (about a second).

``python -m horizon_bench.detector.fpga.rtl.cost SEQ/detections/NAME.json`` synthesizes what a detection's
``hardware`` object lacks (under ``nice``; seconds to a minute per camera design) and rewrites it.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from pathlib import Path

from horizon_bench.core.jsontext import json_text
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.fpga.roms import Roms
from horizon_bench.detector.fpga.rtl import synth
from horizon_bench.detector.fpga.rtl.core import CoreParams, cycles_per_frame
from horizon_bench.detector.fpga.rtl.table1 import CONFIGS, PAPER, frame_ms
from horizon_bench.scenes.sequence import open_sequence, write_json

DEFAULT_CORE = CoreParams("speed", 1)  # the smallest pipelined core: one rotation at a time
COST_KEYS = ("cycles", "clock_mhz", "time_ms", "LUT", "FF", "DSP", "BRAM_18K")


def synth_command(meta_path: Path | str) -> str:
    """The shell command that synthesizes the configuration of the detections at ``meta_path``."""
    return f"nice -n 19 .venv/bin/python -m horizon_bench.detector.fpga.rtl.cost {meta_path}"


def paper_clock_mhz(params: CoreParams, distort: bool) -> tuple[float, str]:
    """The paper's Table 1 clock (MHz) for the column of the same strategy and distortion, and its name."""
    for k, c in enumerate(CONFIGS):
        if c.distort == distort and c.params.strategy == params.strategy:
            return float(PAPER["clock_mhz"][k]), c.label
    raise ValueError(f"no Table 1 column for {params.strategy}, distortion {distort}")


def hardware_cost(roms: Roms, params: CoreParams = DEFAULT_CORE, synthesize_missing: bool = False,
                  cache_dir: Path | None = None, route_missing: bool = False) -> dict:  # fmt: skip
    """Cost of the core for ``roms`` (one camera, design and search) and ``params``.

    Keys: ``strategy``, ``lanes``, ``distortion``, ``camera`` ("WxH"), ``cycles`` (per frame),
    ``clock_mhz``, ``clock_source``, ``time_ms`` (per frame at that clock), ``LUT``, ``FF``, ``DSP``,
    ``BRAM_18K`` (Yosys xcup cell counts, None when not synthesized), ``synthesis`` (what gave the
    counts) and ``key`` (the xcup netlist hash). With ``synthesize_missing`` a missing xcup result
    is synthesized (written to ``cache_dir``, default the user cache); with ``route_missing`` a missing
    ECP5 synthesis and place-and-route too (minutes)."""
    text = synth.rtlil(roms, params)
    distort = bool(roms.spec.distort)
    cam = roms.camera
    out: dict = {"strategy": params.strategy, "lanes": params.lanes, "distortion": distort,
                 "camera": f"{cam.width}x{cam.height}", "cycles": cycles_per_frame(roms, params)}  # fmt: skip
    ecp5 = synth.cached(roms, params, "ecp5", text=text)
    if ecp5 is None and route_missing:
        ecp5 = synth.synthesize(roms, params, "ecp5", cache_dir=cache_dir)
    if ecp5 is not None and ecp5.get("fmax_mhz"):
        out["clock_mhz"], out["clock_source"] = float(ecp5["fmax_mhz"]), "nextpnr ECP5-85k, this netlist"
    else:
        clock, label = paper_clock_mhz(params, distort)
        out["clock_mhz"] = clock
        out["clock_source"] = f"the paper's Table 1 clock ({label}, UltraScale+); no P&R of this netlist"
    out["time_ms"] = round(frame_ms(out["cycles"], out["clock_mhz"]), 4)
    xcup = synth.cached(roms, params, "xcup", text=text)
    if xcup is None and synthesize_missing:
        xcup = synth.synthesize(roms, params, "xcup", cache_dir=cache_dir)
    counts = (xcup or {}).get("counts", {})
    out.update({k: counts.get(k) for k in ("LUT", "FF", "DSP", "BRAM_18K")})
    out["synthesis"] = "yosys synth_xilinx -family xcup (cached)" if xcup else "not yet synthesized"
    out["key"] = synth.design_key(roms, params, "xcup", text)
    return out


def summary_line(hw: Mapping) -> str:
    """One line for people: cycles, MHz and its source, ms per frame, LUT/FF/DSP/BRAM (or how to get them)."""
    if hw.get("error"):
        return f"hardware cost unavailable: {hw['error']}"
    head = (f"{hw.get('strategy')} core, {hw.get('lanes')} lane(s), {hw.get('camera')}: {hw.get('cycles'):,} cycles"
            f" = {hw.get('time_ms'):.3f} ms at {hw.get('clock_mhz'):g} MHz ({hw.get('clock_source')})")  # fmt: skip
    if hw.get("LUT") is None:
        return f"{head}; LUT/FF/DSP/BRAM not yet synthesized: {hw.get('command', '')}"
    return head + "; " + ", ".join(f"{k} {hw.get(k):,}" for k in ("LUT", "FF", "DSP", "BRAM_18K")) + " (Yosys xcup)"


def combine(per_camera: Mapping[str, dict]) -> dict:
    """One ``hardware`` object for a rig: the costliest camera's figures (most cycles), the cameras
    named; ``per_camera`` only when their netlists differ."""
    if not per_camera:
        return {}
    name, worst = max(per_camera.items(), key=lambda kv: kv[1].get("cycles") or 0)
    out = {**worst, "cameras": list(per_camera)}
    if len({c.get("key") for c in per_camera.values()}) > 1:
        out["per_camera"] = dict(per_camera)
        out["costliest_camera"] = name
    return out


def detection_cost(detector, calibrations: Mapping, meta_path: Path | str, synthesize_missing: bool = False,
                   cache_dir: Path | None = None) -> dict:  # fmt: skip
    """The ``hardware`` object of a ``gradient-sampling-fxp`` detector's run over cameras
    ``calibrations`` (name -> Calibration); never raises: a failure is reported in ``error``."""
    try:
        per = {str(n): hardware_cost(detector.roms(cal), DEFAULT_CORE, synthesize_missing, cache_dir)
               for n, cal in calibrations.items()}  # fmt: skip
    except Exception as exc:  # a missing extra, an unbuildable design: the run still counts
        return {"error": f"{type(exc).__name__}: {str(exc)[:300]}"}
    out = combine(per)
    if out.get("LUT") is None:
        out["command"] = synth_command(meta_path)
    return out


def update_detection(meta_path: Path, cache_dir: Path | None = None) -> dict:
    """Synthesize what the detections at ``meta_path`` (``SEQ/detections/NAME.json``) lack and
    rewrite its ``hardware`` object; returns it."""
    with open_sequence(Path(meta_path).resolve().parent.parent, "synthesize") as seq:
        meta = json.loads(Path(meta_path).read_text(encoding="utf-8"))
        det = make_detector(meta["detector"], meta["params"])
        cals = {c: seq.calibration(c) for c in seq.camera_names}
        per = {c: hardware_cost(det.roms(cal), DEFAULT_CORE, True, cache_dir) for c, cal in cals.items()}
        meta["hardware"] = combine(per)
        write_json(Path(meta_path), meta)
    return meta["hardware"]


def main(argv: list[str] | None = None) -> int:
    """``python -m horizon_bench.detector.fpga.rtl.cost SEQ/detections/NAME.json [--cache-dir DIR]``."""
    ap = argparse.ArgumentParser(prog="python -m horizon_bench.detector.fpga.rtl.cost", description=main.__doc__)
    ap.add_argument("meta", type=Path, help="SEQ/detections/NAME.json of a gradient-sampling-fxp run")
    ap.add_argument("--cache-dir", type=Path, default=None, help="where results go (default: the user cache)")
    a = ap.parse_args(argv)
    hw = update_detection(a.meta, a.cache_dir)
    print(json_text({k: hw.get(k) for k in (*COST_KEYS, "clock_source", "synthesis")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
