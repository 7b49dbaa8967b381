"""The constant tables of the datapath (ROMs), as integer codes of their signals' formats.

Everything that depends only on the camera, its mount and the search parameters is computed
once, offline, in double precision and converted exactly to its format (with the format's
quantization). A constant that does not fit its format is a design error, never wrapped.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.detector.fpga.fixed import from_double
from horizon_bench.detector.fpga.formats import Design
from horizon_bench.detector.gradient_sampling import ideal_extent
from horizon_bench.detector.prior import ENDPOINT_SAMPLES
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.camera import Camera


@dataclass(frozen=True)
class SearchSpec:
    """The search's parameters as the hardware sees them (angles in degrees, lengths in px)."""

    samples: int = 20
    deg_range: float = 15.0
    deg_step: float = 1.0
    shift_range_px: float = 120.0
    shift_step_px: float = 5.0
    gap_steps: int = 1
    length_factor: float = 2.0
    min_pairs: int = 3
    distort: bool = True

    @property
    def shift_steps(self) -> int:
        return math.floor(self.shift_range_px / self.shift_step_px + 1e-9)

    @property
    def angles_deg(self) -> np.ndarray:
        n = math.floor(self.deg_range / self.deg_step + 1e-9)
        return np.arange(-n, n + 1) * self.deg_step


@dataclass(frozen=True, eq=False)
class Roms:
    """ROM contents (codes) for one design, camera, mount and search."""

    design: Design
    camera: Camera
    spec: SearchSpec
    camera_distortion: bool  # the prior's end points see the lens
    euler_sin: np.ndarray  # quarter-wave sine, 2^(A-2) + 1 words (euler_trig)
    btoc: np.ndarray  # (3, 3) R_cb = R_bc^T (btoc)
    aspect: int  # fy / fx (btoc)
    tstep: int  # 2 / (M - 1), the end-point sampling step over the half length (btoc)
    focal: np.ndarray  # fx, fy (focal)
    inv_focal: np.ndarray  # 1/fx, 1/fy (inv_focal)
    kcoef: np.ndarray  # k1, k2 (kcoef)
    poly_one: int  # 1.0 (poly)
    rsqrt_three: int  # 3.0 (rsqrt)
    principal: np.ndarray  # cx, cy (coord)
    box: np.ndarray  # u0, u1, v0, v1: ideal-pixel extent of the image (coord)
    radius_sq: int  # (undistorted corner radius in px)^2 (dist_sq)
    rsqrt_seed: np.ndarray  # 1/sqrt of the mid-points of [0.25, 1) in 3 * 2^(B-2) cells (rsqrt)
    rot_cos: np.ndarray  # (R,) rot_trig
    rot_sin: np.ndarray  # (R,) rot_trig
    offsets: np.ndarray  # (S,) base points along the line, px (coord)
    shifts: np.ndarray  # (G,) grid points along the normal, px (coord)
    endpoint_samples: int = ENDPOINT_SAMPLES


def _fitting_width(x: float, design: Design, signal: str, width: int, power: int) -> int | None:
    """The smallest (``power`` < 0) or largest (``power`` > 0) image width (px) at which a constant,
    ``x`` at ``width`` and growing as width**power at a fixed field of view, fits ``signal``'s
    format; None where none does."""
    f = design[signal]
    bound = f.value(f.max_code) if x > 0 else f.value(f.min_code)
    if x == 0 or bound == 0 or (bound > 0) != (x > 0):
        return None
    estimate = width * (bound / x) ** (1.0 / power)
    w, step = (max(1, math.ceil(estimate)), 1) if power < 0 else (math.floor(estimate), -1)
    while 1 <= w <= 1 << 20:  # the estimate is the exact width but for rounding: a step or two
        if not from_double(x * (w / width) ** power, f)[1]:
            return w
        w += step
    return None


def rom_word(x: float, design: Design, signal: str, what: str, size: tuple[int, int] | None = None) -> int:
    """One constant as a code of ``signal``'s format; refuses a constant that overflows.

    ``size``: (image width in px, power) for a constant that grows as the image's width**power at a
    fixed field of view (a focal length: 1, its inverse: -1), so that the refusal says the image is
    too narrow or too wide for the format, and which width the format takes."""
    code, over = from_double(float(x), design[signal])
    if over:
        f = design[signal]
        lo, hi = f.value(f.min_code), f.value(f.max_code)
        allowed = f"{f.hls} holds [{lo:g}, {hi:g}]"
        if size is not None:
            width, power = size
            fits = _fitting_width(float(x), design, signal, width, power)
            # A constant that falls as the image grows (1/focal length) overflows on small images.
            too, bound = ("narrow", "at least") if power < 0 else ("wide", "at most")
            allowed += f"; the image, {width} px wide, is too {too} for the {design.name} formats"
            if fits is not None:
                allowed += f": at its field of view, its {what} fits images {bound} {fits} px wide"
            allowed += f" (or give {signal} more integer bits)"
        raise InvalidParameterError(f"formats.{signal}", f"{what} = {x:g}", allowed)
    return code


def _words(xs, design: Design, signal: str, what: str, size: tuple[int, int] | None = None) -> np.ndarray:
    codes = [rom_word(x, design, signal, what, size) for x in np.ravel(xs)]
    return np.array(codes, dtype=np.int64).reshape(np.shape(xs))


@functools.lru_cache(maxsize=64)
def build_roms(design: Design, camera: Camera, mount: Mount, spec: SearchSpec) -> Roms:
    """All ROM contents; cached per design, camera, mount and search."""
    a_bits = design["trig_addr"].word
    quarter = 1 << (a_bits - 2)
    sines = np.sin(2.0 * np.pi * np.arange(quarter + 1) / (1 << a_bits))
    b_bits = design.rsqrt_seed_bits
    cells = np.arange(3 << (b_bits - 2)) + (1 << (b_bits - 2)) + 0.5
    seed = 1.0 / np.sqrt(cells / (1 << b_bits))
    half = 0.5 * spec.length_factor * camera.width
    k = spec.shift_steps + spec.gap_steps
    radius_px = camera.undistorted_corner_radius() * camera.fy
    w = camera.width  # the constants that scale with the image say so when they overflow
    return Roms(
        design=design,
        camera=camera,
        spec=spec,
        camera_distortion=camera.has_distortion,
        euler_sin=_words(sines, design, "euler_trig", "sin"),
        btoc=_words(mount.body_from_camera().T, design, "btoc", "body-to-camera entry"),
        aspect=rom_word(camera.fy / camera.fx, design, "btoc", "fy/fx"),
        tstep=rom_word(2.0 / (ENDPOINT_SAMPLES - 1), design, "btoc", "end-point step"),
        focal=_words([camera.fx, camera.fy], design, "focal", "focal length", (w, 1)),
        inv_focal=_words([1.0 / camera.fx, 1.0 / camera.fy], design, "inv_focal", "1/focal length", (w, -1)),
        kcoef=_words([camera.k1, camera.k2], design, "kcoef", "k1/k2"),
        poly_one=rom_word(1.0, design, "poly", "1"),
        rsqrt_three=rom_word(3.0, design, "rsqrt", "3"),
        principal=_words([camera.cx, camera.cy], design, "coord", "principal point", (w, 1)),
        box=_words(ideal_extent(camera, spec.distort), design, "coord", "ideal extent", (w, 1)),
        radius_sq=rom_word(radius_px * radius_px, design, "dist_sq", "corner radius^2", (w, 2)),
        rsqrt_seed=_words(seed, design, "rsqrt", "rsqrt seed"),
        rot_cos=_words(np.cos(np.radians(spec.angles_deg)), design, "rot_trig", "cos"),
        rot_sin=_words(np.sin(np.radians(spec.angles_deg)), design, "rot_trig", "sin"),
        offsets=_words(np.linspace(-half, half, spec.samples), design, "coord", "base point offset", (w, 1)),
        shifts=_words(np.arange(-k, k + 1) * spec.shift_step_px, design, "coord", "shift"),
    )
