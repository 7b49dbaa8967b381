"""Errors a user can fix. The command line prints them as one line, without a traceback."""

from __future__ import annotations

import math
from typing import Any


class HorizonBenchError(Exception):
    """Base class of every error caused by input: a bad value, a bad file, a missing tool."""


class InvalidParameterError(HorizonBenchError, ValueError):
    """A parameter outside its allowed range; the message names field, value and the range."""

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is not allowed: {allowed}")


class DistortionFoldError(InvalidParameterError):
    """k1/k2 distortion that is not one-to-one over the image, so it cannot be inverted."""


class SequenceError(HorizonBenchError):
    """A sequence directory, or one of its files, that is missing, incomplete or of another schema."""


class CalibrationFileError(HorizonBenchError):
    """A calibration file that cannot be read or lacks a required entry."""


def require_finite(field: str, value: float) -> float:
    """Return ``value`` as float, or raise naming ``field`` if it is NaN or infinite."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(field, value, "must be a finite number") from None
    if not math.isfinite(x):
        raise InvalidParameterError(field, value, "must be a finite number")
    return x


def require_positive(field: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not finite and strictly positive."""
    x = require_finite(field, value)
    if x <= 0.0:
        raise InvalidParameterError(field, value, "must be a finite number > 0")
    return x


def require_range(field: str, value: float, lo: float, hi: float, unit: str = "") -> float:
    """Return ``value`` as float, or raise if it is not finite and within ``[lo, hi]``."""
    x = require_finite(field, value)
    if not lo <= x <= hi:
        suffix = f" {unit}" if unit else ""
        raise InvalidParameterError(field, value, f"must lie in [{lo:g}, {hi:g}]{suffix}")
    return x


def require_positive_int(field: str, value: Any) -> int:
    """Return ``value`` as int, or raise if it is not a whole number >= 1."""
    ok = (
        not isinstance(value, bool)
        and isinstance(value, (int, float))
        and math.isfinite(value)
        and value == int(value)
        and value >= 1
    )
    if not ok:
        raise InvalidParameterError(field, value, "must be a whole number >= 1")
    return int(value)
