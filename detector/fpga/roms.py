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
from horizon_bench.detector.fpga.fixed import from_double
from horizon_bench.detector.fpga.formats import Design
from horizon_bench.detector.gradient_sampling import ideal_extent
from horizon_bench.detector.prior import ENDPOINT_SAMPLES
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.errors import InvalidParameterError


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


def rom_word(x: float, design: Design, signal: str, what: str) -> int:
    """One constant as a code of ``signal``'s format; refuses a constant that overflows."""
    code, over = from_double(float(x), design[signal])
    if over:
        f = design[signal]
        lo, hi = f.value(f.min_code), f.value(f.max_code)
        raise InvalidParameterError(f"formats.{signal}", f"{what} = {x:g}", f"{f.hls} holds [{lo:g}, {hi:g}]")
    return code


def _words(xs, design: Design, signal: str, what: str) -> np.ndarray:
    return np.array([rom_word(x, design, signal, what) for x in np.ravel(xs)], dtype=np.int64).reshape(np.shape(xs))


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
    return Roms(
        design=design,
        camera=camera,
        spec=spec,
        camera_distortion=camera.has_distortion,
        euler_sin=_words(sines, design, "euler_trig", "sin"),
        btoc=_words(mount.body_from_camera().T, design, "btoc", "body-to-camera entry"),
        aspect=rom_word(camera.fy / camera.fx, design, "btoc", "fy/fx"),
        tstep=rom_word(2.0 / (ENDPOINT_SAMPLES - 1), design, "btoc", "end-point step"),
        focal=_words([camera.fx, camera.fy], design, "focal", "focal length"),
        inv_focal=_words([1.0 / camera.fx, 1.0 / camera.fy], design, "inv_focal", "1/focal length"),
        kcoef=_words([camera.k1, camera.k2], design, "kcoef", "k1/k2"),
        poly_one=rom_word(1.0, design, "poly", "1"),
        rsqrt_three=rom_word(3.0, design, "rsqrt", "3"),
        principal=_words([camera.cx, camera.cy], design, "coord", "principal point"),
        box=_words(ideal_extent(camera, spec.distort), design, "coord", "ideal extent"),
        radius_sq=rom_word(radius_px * radius_px, design, "dist_sq", "corner radius^2"),
        rsqrt_seed=_words(seed, design, "rsqrt", "rsqrt seed"),
        rot_cos=_words(np.cos(np.radians(spec.angles_deg)), design, "rot_trig", "cos"),
        rot_sin=_words(np.sin(np.radians(spec.angles_deg)), design, "rot_trig", "sin"),
        offsets=_words(np.linspace(-half, half, spec.samples), design, "coord", "base point offset"),
        shifts=_words(np.arange(-k, k + 1) * spec.shift_step_px, design, "coord", "shift"),
    )
