"""``gradient-sampling-fxp``: the gradient-sampling detector run through the fixed-point datapath.

The search's parameters are those of ``gradient-sampling``; ``formats`` names the design (a file
of ``detector/fpga/formats/`` or a path) and ``model`` picks the compiled integer fast path or the
apytypes reference (slower; the two are bit-identical). Integer images are read as they are; a
float image is first quantized to 16 bits. Each detection's ``extra["columns"]`` carries the
frame's overflow count per signal (``ovf_SIGNAL``) and their total, which ``detect`` writes as
columns of the detections table.
"""

from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path
from typing import Literal

import numpy as np
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.detector.base import Detection, Detector, FrameInput, raw_image
from horizon_bench.detector.fpga import apy_model
from horizon_bench.detector.fpga.apy_model import FxResult
from horizon_bench.detector.fpga.fast import FastPath
from horizon_bench.detector.fpga.formats import SIGNALS, Design, load_design, validated_design_name
from horizon_bench.detector.fpga.roms import Roms, SearchSpec, build_roms
from horizon_bench.detector.gradient_sampling import GradientSamplingParams
from horizon_bench.detector.prior import PixelLine, from_pixels
from horizon_bench.scenes.calibration import Calibration
from pydantic import field_validator


class GradientSamplingFxpParams(GradientSamplingParams):
    formats: str = "default"
    model: Literal["fast", "apytypes"] = "fast"

    @field_validator("formats")
    @classmethod
    def _known_design(cls, v: str) -> str:
        return validated_design_name(v)


def overflow_columns(overflows: dict[str, int]) -> dict[str, int]:
    """Per-frame columns: ``ovf_SIGNAL`` for every signal and ``ovf_total``."""
    cols = {f"ovf_{s}": int(overflows.get(s, 0)) for s in SIGNALS}
    cols["ovf_total"] = sum(cols.values())
    return cols


def integer_image(image: np.ndarray) -> tuple[np.ndarray, int]:
    """The image as the datapath reads it (8- or 16-bit integers) and its full-scale code."""
    img, full = raw_image(image)
    if img.dtype.kind == "f":
        img = np.floor(np.clip(img, 0.0, 1.0) * 65535.0 + 0.5).astype(np.uint16)
        full = 65535.0
    return np.ascontiguousarray(img), int(full)


class GradientSamplingFxp(Detector):
    """The paper's search as a bit-accurate fixed-point FPGA datapath (formats from a file)."""

    name = "gradient-sampling-fxp"
    Params = GradientSamplingFxpParams

    def __init__(self, params: GradientSamplingFxpParams | None = None) -> None:
        super().__init__(params)
        self.design: Design = load_design(self.params.formats)
        self._fast: dict[int, FastPath] = {}

    def spec(self, calibration: Calibration) -> SearchSpec:
        p = self.params
        distort = calibration.camera.has_distortion if p.distortion is None else bool(p.distortion)
        return SearchSpec(p.samples, p.deg_range, p.deg_step, p.shift_range_px, p.shift_step_px, p.gap_steps,
                          p.length_factor, p.min_pairs, distort)  # fmt: skip

    def roms(self, calibration: Calibration) -> Roms:
        return build_roms(self.design, calibration.camera, calibration.mount, self.spec(calibration))

    def describe_cost(self, calibrations: dict[str, Calibration], meta_path: Path) -> dict:
        """The ``hardware`` object of a run over cameras ``calibrations``: cycles per frame, clock (MHz),
        time per frame (ms), LUT/FF/DSP/BRAM_18K of the speed core with 1 lane (``detector.fpga.rtl.cost``);
        the counts are None until synthesized, with the command that does it (for ``meta_path``)."""
        from horizon_bench.detector.fpga.rtl.cost import detection_cost

        return detection_cost(self, calibrations, meta_path)

    def prepare(self, calibration: Calibration) -> None:
        self.roms(calibration)  # a constant that does not fit its format stops here, before any frame

    def datapath(self, image: np.ndarray, frame: FrameInput) -> tuple[FxResult, Roms, int]:
        """The raw datapath result for one frame, its ROMs and the image's full-scale code."""
        roms = self.roms(frame.calibration)
        img, full = integer_image(image)
        if img.shape != (roms.camera.height, roms.camera.width):
            raise HorizonBenchError(f"image {img.shape} does not match the camera")
        if self.params.model == "apytypes":
            return apy_model.run_frame(self.design, roms, img, frame.ahrs_pitch_deg, frame.ahrs_roll_deg), roms, full
        fast = self._fast.get(id(roms))
        if fast is None or fast.roms is not roms:
            fast = self._fast[id(roms)] = FastPath(roms)
        return fast.run(img, frame.ahrs_pitch_deg, frame.ahrs_roll_deg), roms, full

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        angles = (frame.ahrs_yaw_deg, frame.ahrs_pitch_deg, frame.ahrs_roll_deg)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in angles):
            return Detection(valid=False, extra={"reason": "no AHRS attitude", "columns": overflow_columns({})})
        try:
            res, roms, full = self.datapath(image, frame)
        except HorizonBenchError as exc:
            if "does not match" in str(exc):
                return Detection(valid=False, extra={"reason": str(exc), "columns": overflow_columns({})})
            raise
        extra = {"columns": overflow_columns(res.overflows)}
        if not res.valid:
            return Detection(valid=False, extra={**extra, "reason": res.reason})
        d = self.design
        # The contrast threshold is a comparison of exact rationals: acc / count / full >= min_contrast.
        score = Fraction(res.acc, 1 << d["acc"].frac) / res.count / full if d["acc"].frac >= 0 else \
            Fraction(res.acc * (1 << -d["acc"].frac)) / res.count / full  # fmt: skip
        if score < Fraction(self.params.min_contrast):
            return Detection(valid=False, score=float(score), extra={**extra, "reason": "no contrast"})
        fc, fn = d["coord"].lsb, d["normal"].lsb
        point = np.array(res.point, dtype=float) * fc
        normal = np.array(res.normal, dtype=float) * fn
        spec = roms.spec
        extra.update(
            rotation_deg=float(spec.angles_deg[res.rotation]),
            shift_px=float((res.shift - spec.shift_steps) * spec.shift_step_px),
            shift_index=int(res.shift - spec.shift_steps),
            endpoints_px=(np.array(res.ends, dtype=float).reshape(2, 2) * fc).tolist() if res.ends_found else None,
        )
        return Detection(
            valid=True,
            line=from_pixels(roms.camera, PixelLine(point, normal)),
            point_px=point,
            normal_px=normal,
            score=float(score),
            extra=extra,
        )
