"""The detector interface, its result, and the registry (built-in detectors and entry points).

A detector is built from its parameters, prepared once per camera, then called per image with
the frame's AHRS attitude (which vision-only detectors ignore). It must never raise on bad
images or priors: it returns ``valid = False`` instead.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import Any, ClassVar

import numpy as np
from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.horizon_curve import DistortedLine
from horizon_bench.scenes.lines import HorizonLine
from horizon_bench.scenes.spec import format_validation_error
from pydantic import BaseModel, ConfigDict, ValidationError

ENTRY_POINT_GROUP = "horizon_bench.detectors"

# What "right" means for a confidence (``Detector.confidence``): the line within this angle of the
# truth, and its Hesse distance within this share of the image height.
RIGHT_DEG = 1.0
RIGHT_HEIGHT_SHARE = 0.01


class Params(BaseModel):
    """Base of every detector's parameters: unknown keys and bad values are refused."""

    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass(frozen=True)
class FrameInput:
    """What a detector gets besides the image: the calibration and the AHRS attitude (degrees)."""

    calibration: Calibration
    ahrs_yaw_deg: float = math.nan
    ahrs_pitch_deg: float = math.nan
    ahrs_roll_deg: float = math.nan

    @classmethod
    def from_row(cls, calibration: Calibration, row: Any) -> FrameInput:
        """The input for one row of frames.parquet (a named tuple, a pandas row or a dict):
        its AHRS prior ``ahrs_yaw_deg``, ``ahrs_pitch_deg``, ``ahrs_roll_deg`` (NaN when absent)."""
        get = row.get if isinstance(row, dict) else lambda k, d: getattr(row, k, d)
        return cls(calibration, *(float(get(f"ahrs_{a}_deg", math.nan)) for a in ("yaw", "pitch", "roll")))


@dataclass
class Detection:
    """A horizon estimate. ``line`` is in undistorted normalized coordinates (normal to the ground);
    ``point_px`` and ``normal_px`` give it in ideal pixels; ``polyline_px`` is the distorted curve."""

    valid: bool
    line: HorizonLine | None = None
    point_px: np.ndarray | None = None
    normal_px: np.ndarray | None = None
    polyline_px: list[np.ndarray] = field(default_factory=list)
    score: float = math.nan
    runtime_s: float = math.nan
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def roll_deg(self) -> float:
        return self.line.roll_deg if self.valid and self.line else math.nan

    @property
    def pitch_deg(self) -> float:
        return self.line.pitch_deg if self.valid and self.line else math.nan


INVALID = Detection(valid=False)


class Detector:
    """Subclass this, set ``name`` and ``Params``, and implement :meth:`detect`."""

    name: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = Params
    uses_prior: ClassVar[bool] = True
    # True when ``Detection.score`` is a confidence: the probability, calibrated on the presets
    # suite, that the detection is right (within ``RIGHT_DEG`` and ``RIGHT_HEIGHT_SHARE`` of the
    # truth, see ``benchmark`` for the scoring); the leaderboard's reliability table reads it.
    confidence: ClassVar[bool] = False

    def __init__(self, params: Params | None = None) -> None:
        self.params = params if params is not None else self.Params()

    def prepare(self, calibration: Calibration) -> None:
        """Precompute what depends on the camera only (called before the first image of a camera)."""

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        raise NotImplementedError

    def run(self, image: np.ndarray, frame: FrameInput) -> Detection:
        """``detect``, timed, with the distorted polyline filled in."""
        t0 = time.perf_counter()
        det = self.detect(image, frame)
        det.runtime_s = time.perf_counter() - t0
        if det.valid and det.line is not None and not det.polyline_px:
            det.polyline_px = DistortedLine.from_line(frame.calibration.camera, det.line).polyline()
        return det


def normalize_image(image: np.ndarray) -> np.ndarray:
    """A 2-D image as float32 in [0, 1] of its type's full scale (8- and 16-bit, or float)."""
    img = np.asarray(image)
    if img.ndim == 3:
        img = img.mean(axis=2)
    if img.dtype == np.uint8:
        return img.astype(np.float32) / 255.0
    if img.dtype == np.uint16:
        return img.astype(np.float32) / 65535.0
    return np.nan_to_num(img.astype(np.float32), nan=0.0, posinf=1.0, neginf=0.0)


def size_mismatch(img: np.ndarray, camera) -> Detection | None:
    """The invalid detection a detector answers for a 2-D image whose size is not the camera's
    (naming both), or None when it fits."""
    if img.shape == (camera.height, camera.width):
        return None
    size = "x".join(str(n) for n in img.shape[1::-1])
    reason = f"image {size} does not match the camera ({camera.width}x{camera.height})"
    return Detection(valid=False, extra={"reason": reason})


def raw_image(image: np.ndarray) -> tuple[np.ndarray, float]:
    """A 2-D image to read pixels from without converting it, and its full-scale value.

    Integer images stay as they are (a compiled kernel reads them directly); anything else
    becomes float32 in [0, 1] through :func:`normalize_image`.
    """
    img = np.asarray(image)
    if img.ndim == 2 and img.dtype in (np.uint8, np.uint16):
        return img, float(np.iinfo(img.dtype).max)
    return normalize_image(img), 1.0


# -- the registry --------------------------------------------------------------------------------
_BUILTIN: dict[str, str] = {
    "gradient-sampling": "horizon_bench.detector.gradient_sampling:GradientSampling",
    "ahrs-only": "horizon_bench.detector.ahrs_only:AhrsOnly",
    "undistort-then-search": "horizon_bench.detector.undistort_search:UndistortThenSearch",
    "hough": "horizon_bench.detector.hough:Hough",
    "ettinger": "horizon_bench.detector.ettinger:Ettinger",
    "gradient-sampling-fxp": "horizon_bench.detector.fpga.detector:GradientSamplingFxp",
    "robust": "horizon_bench.detector.robust:Robust",
}


def _load(target: str) -> type[Detector]:
    module, _, attr = target.partition(":")
    mod = __import__(module, fromlist=[attr])
    return getattr(mod, attr)


def available() -> dict[str, str]:
    """Detector names and where they come from (built in, or a package's entry point)."""
    names = dict.fromkeys(_BUILTIN, "built in")
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        names.setdefault(ep.name, f"entry point {ep.value}")
    return names


def detector_class(name: str) -> type[Detector]:
    """The detector class registered as ``name``."""
    if name in _BUILTIN:
        return _load(_BUILTIN[name])
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == name:
            cls = ep.load()
            if not (isinstance(cls, type) and issubclass(cls, Detector)):
                raise HorizonBenchError(f"entry point {name} ({ep.value}) is not a horizon-bench Detector subclass")
            return cls
    raise InvalidParameterError("--detector", name, f"must be one of {', '.join(available())}")


def parse_params(cls: type[Detector], pairs: dict[str, Any] | list[str] | None) -> Params:
    """Parameters from a dict or from ``KEY=VALUE`` strings, validated by the detector's model."""
    data: dict[str, Any] = {}
    if isinstance(pairs, dict):
        data = dict(pairs)
    elif pairs:
        for item in pairs:
            key, sep, value = item.partition("=")
            if not sep or not key:
                raise InvalidParameterError("--param", item, "must be KEY=VALUE")
            data[key.strip()] = value.strip()
    try:
        return cls.Params.model_validate(data)
    except ValidationError as exc:
        allowed = ", ".join(cls.Params.model_fields)
        raise HorizonBenchError(
            f"{format_validation_error(exc, f'detector {cls.name}')} (parameters: {allowed})"
        ) from None


def make_detector(name: str, params: dict[str, Any] | list[str] | None = None) -> Detector:
    """Build detector ``name`` with validated parameters."""
    cls = detector_class(name)
    return cls(parse_params(cls, params))
