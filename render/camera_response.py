"""The camera's tone curve: the ISP's map from the linear signal (share of full scale) to the
stored code value (share of full scale), named per rig (``SensorSpec.response``).

- ``linear``: a raw machine-vision sensor, ``y = x``;
- ``srgb``: IEC 61966-2-1, ``y = 12.92 x`` for ``x <= 0.0031308``, else ``1.055 x^(1/2.4) - 0.055``;
- ``gamma``: ``y = x^(1/gamma)``;
- ``film``: an S-curve in log exposure, the shape of a film's characteristic curve (a
  Naka-Rushton / log-logistic sigmoid), normalised so that full scale stays full scale:
  ``y = (1 + k^c) x^c / (x^c + k^c)`` with contrast ``c = FILM_CONTRAST`` (the toe's slope in
  log-log) and ``k = FILM_MID``: mid grey (0.18) maps to ``(1 + k^c) / 2``, about 0.54, and the
  shoulder rolls the highlights off instead of clipping them hard.

Every curve is strictly increasing on [0, 1], so :func:`linear_signal` undoes it exactly: the
picture check (``render.visibility``) finds the horizon's step in linear light, where the scene
puts it, not in code values, where the curve's shoulder moves a soft edge's steepest point. (For a
colour camera the check undoes the curve on the luminance of the coded channels: exact for
monochrome, within a few hundredths of a pixel at a sky-ground edge for colour.)
"""

from __future__ import annotations

import functools
from typing import get_args

import numpy as np
from horizon_bench.scenes.spec import SensorSpec

RESPONSES: tuple[str, ...] = get_args(SensorSpec.model_fields["response"].annotation)
SRGB_LINEAR_LIMIT = 0.0031308
FILM_CONTRAST = 1.5
FILM_MID = 0.18


def tone_curve(x: np.ndarray, response: str, gamma: float = 2.2) -> np.ndarray:
    """The code value (share of full scale, float64) of the linear signal ``x`` (clipped to [0, 1])."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    if response == "linear":
        return x
    if response == "srgb":
        return np.where(x <= SRGB_LINEAR_LIMIT, 12.92 * x, 1.055 * x ** (1.0 / 2.4) - 0.055)
    if response == "gamma":
        return x ** (1.0 / gamma)
    if response == "film":
        xc, kc = x**FILM_CONTRAST, FILM_MID**FILM_CONTRAST
        return (1.0 + kc) * xc / (xc + kc)
    raise ValueError(f"response = {response!r} is not allowed: one of {', '.join(RESPONSES)}")


@functools.lru_cache(maxsize=16)
def tone_table(response: str, gamma: float, size: int, full_scale: int) -> np.ndarray:
    """:func:`tone_curve` of every integer signal ``n / full_scale``, ``n`` = 0 .. ``size`` - 1 (float64,
    read-only, kept per curve): an integer code ``n`` (an ADC's, or a demosaiced uint16 value) indexes
    it for the very value ``tone_curve(n / full_scale)`` gives, at a small share of its cost per pixel."""
    if size < 1 or full_scale < 1:
        raise ValueError(f"size = {size} and full_scale = {full_scale} are not allowed: both must be at least 1")
    out = tone_curve(np.arange(size) / float(full_scale), response, gamma)
    out.flags.writeable = False
    return out


def linear_signal(y: np.ndarray, response: str, gamma: float = 2.2) -> np.ndarray:
    """The linear signal (share of full scale, float64) whose code value is ``y`` (clipped to [0, 1]):
    the inverse of :func:`tone_curve`."""
    y = np.clip(np.asarray(y, dtype=np.float64), 0.0, 1.0)
    if response == "linear":
        return y
    if response == "srgb":
        return np.where(y <= 12.92 * SRGB_LINEAR_LIMIT, y / 12.92, ((y + 0.055) / 1.055) ** 2.4)
    if response == "gamma":
        return y**gamma
    if response == "film":
        kc = FILM_MID**FILM_CONTRAST
        # y = (1 + kc) xc / (xc + kc)  =>  xc = kc y / (1 + kc - y); y <= 1 keeps the denominator >= kc.
        return (kc * y / (1.0 + kc - y)) ** (1.0 / FILM_CONTRAST)
    raise ValueError(f"response = {response!r} is not allowed: one of {', '.join(RESPONSES)}")
