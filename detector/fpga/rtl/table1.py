"""The paper's Table 1 configurations (speed/area x distortion without/with) at its search parameters,
and its reported figures beside which ``horizon-bench bench fpga`` prints ours."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.detector.fpga.fast import FastPath
from horizon_bench.detector.fpga.formats import load_design
from horizon_bench.detector.fpga.roms import Roms, SearchSpec, build_roms
from horizon_bench.detector.fpga.rtl.core import CoreParams
from horizon_bench.scenes.attitude import Attitude, Mount
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.synthetic import horizon_image

# The default design's camera: 1928x1208 (the paper's AR0231 sensors), 60 deg, mild barrel distortion.
PAPER_CAMERA = Camera.from_fov(1928, 1208, 60.0, -0.08, 0.02)
SPEED_LANES = 1  # one rotation at a time: the smallest pipelined core


@dataclass(frozen=True)
class Config:
    """One column of Table 1."""

    label: str
    distort: bool
    params: CoreParams


CONFIGS = (
    Config("no-distortion speed", False, CoreParams("speed", SPEED_LANES)),
    Config("no-distortion area", False, CoreParams("area")),
    Config("distortion speed", True, CoreParams("speed", SPEED_LANES)),
    Config("distortion area", True, CoreParams("area")),
)

# Table 1 of Hiba et al. (2020), Vitis HLS floating point on a Zynq UltraScale+ XCZU9EG, same column order.
PAPER = {
    "clock_mhz": (110.0, 72.0, 100.0, 72.0),
    "time_ms": (1.2, 1.8, 1.4, 2.0),
    "DSP": (70, 48, 211, 75),
    "FF": (20_336, 14_056, 42_624, 30_163),
    "LUT": (26_698, 23_554, 49_408, 34_744),
    "BRAM_18K": (2, 2, 2, 2),
}


def paper_roms(distort: bool, spec: SearchSpec | None = None) -> Roms:
    """The default design's ROMs at the paper's search (20 samples, +-15 deg / 1 deg, +-120 px / 5 px)."""
    spec = spec or SearchSpec()
    spec = SearchSpec(**{**spec.__dict__, "distort": distort})
    return build_roms(load_design("default"), PAPER_CAMERA, Mount(), spec)


def frame_ms(cycles: int, clock_mhz: float) -> float:
    """Milliseconds per frame for ``cycles`` at ``clock_mhz``."""
    return cycles / (clock_mhz * 1e3) if clock_mhz and math.isfinite(clock_mhz) else float("nan")


# The small search simulated for the bench and the tests: 5 rotations, 7 grid points, 8 samples, 160x120.
SMALL_CAMERA = Camera.from_fov(160, 120, 60.0, -0.1, 0.02)
SMALL_SPEC = SearchSpec(samples=8, deg_range=2.0, deg_step=1.0, shift_range_px=10.0, shift_step_px=5.0,
                        length_factor=1.2)  # fmt: skip


def small_frames(distort: bool, n: int = 3, seed: int = 7):
    """(roms, image, prior, fast-path result) for ``n`` synthetic 160x120 frames at the small search."""
    spec = SearchSpec(**{**SMALL_SPEC.__dict__, "distort": distort})
    roms = build_roms(load_design("default"), SMALL_CAMERA, Mount(), spec)
    fast = FastPath(roms)
    gen = np.random.default_rng(seed)
    out = []
    for k in range(n):
        att = Attitude(0.0, float(gen.uniform(-4, 6)), float(gen.uniform(-20, 20)))
        img = horizon_image(SMALL_CAMERA, att, seed=seed * 10 + k)
        res = fast.run(img, att.pitch_deg + float(gen.normal(0, 1.5)), att.roll_deg + float(gen.normal(0, 1.5)))
        out.append((roms, img, (*res.prior_center, *res.prior_normal), res))
    return out
