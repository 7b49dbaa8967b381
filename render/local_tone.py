"""Local tone mapping of an HDR capture (``SensorSpec.local_tone``): cameras made for scenes of
a wide range (phones, action and drone cameras in their "HDR" modes) capture it without clipping
(several exposures merged, or a dual-gain readout) and compress its large-scale brightness range
while keeping its fine detail, so a dim foreground under a bright sky keeps its texture and the
sky does not burn out.

Where it acts: on the exposed linear light (share of full scale, not yet clipped by the well),
before the shot and read noise and the ADC, so each region is read as if exposed by its own gain
(``render.sensor``). What it does, per pixel, on luminance ``L`` (Rec. 709 weights):

- the base ``B``: ``log2 L`` smoothed by a self-guided filter (He, Sun and Tang 2013: radius
  ``r = ceil(BASE_RADIUS_FRACTION * image diagonal)`` px, regulariser ``BASE_EPS`` in squared
  stops), which follows strong steps (the horizon: several stops across a few pixels) and smooths
  the weaker ones (fields against fields, the ground's texture), so the horizon keeps its step
  without a wide halo while the fields keep their contrast to each other;
- the gain ``2^(-s (B - log2 PIVOT))``, clipped to at most ``MAX_GAIN``: a region of uniform
  luminance ``L`` becomes ``PIVOT^s L^(1 - s)`` (its large-scale contrast to the pivot raised to
  the power ``1 - s``), while detail inside it (``log2 L - B``) is kept;
- every channel is multiplied by the same gain (hue and saturation kept) and clipped to [0, 1].

``s = 0`` is the identity (the default: the camera has no local tone mapping).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from horizon_bench.core.images import LUMA

PIVOT = 0.18  # linear mid grey: the level the mapping leaves where it is
BASE_RADIUS_FRACTION = 0.02  # of the image diagonal: 16 px at 640x480, 32 px at 1280x960
BASE_EPS = 1.0  # squared stops: steps much stronger than a stop (the horizon) are followed, weaker ones smoothed
MAX_GAIN = 8.0  # at most three stops of lift, as a camera bounds its shadow gain (noise)
FLOOR = 1e-4  # share of full scale: the darkest level the logarithm sees


def base_radius_px(height: int, width: int) -> int:
    """The guided filter's window radius (px) for an image of ``height`` x ``width``."""
    return max(1, math.ceil(BASE_RADIUS_FRACTION * math.hypot(height, width)))


def box_mean(x: np.ndarray, radius: int) -> np.ndarray:
    """The mean over the (2 radius + 1)^2 window around each pixel, the window cut at the image's
    border (the mean over the pixels inside it)."""
    k = (2 * radius + 1, 2 * radius + 1)
    total = cv2.boxFilter(x, -1, k, normalize=False, borderType=cv2.BORDER_CONSTANT)
    count = cv2.boxFilter(np.ones_like(x), -1, k, normalize=False, borderType=cv2.BORDER_CONSTANT)
    return total / count


def guided_self(p: np.ndarray, radius: int, eps: float) -> np.ndarray:
    """The guided filter of ``p`` (H, W float) guided by itself, window radius ``radius`` px and
    regulariser ``eps`` (units of ``p`` squared): ``q = mean(a) p + mean(b)`` with, per window,
    ``a = var / (var + eps)`` and ``b = (1 - a) mean``."""
    p = np.asarray(p, np.float64)
    mean = box_mean(p, radius)
    var = np.maximum(box_mean(p * p, radius) - mean * mean, 0.0)
    a = var / (var + eps)
    b = (1.0 - a) * mean
    return box_mean(a, radius) * p + box_mean(b, radius)


def local_tone_map(value: np.ndarray, strength: float) -> np.ndarray:
    """The linear light ``value`` (H, W) or (H, W, 3), share of full scale (above 1 where a plain
    sensor would clip), after local tone mapping of ``strength`` in [0, 1] (float64, clipped to
    [0, 1]); 0 returns it unchanged."""
    if not 0.0 <= strength <= 1.0:
        raise ValueError(f"sensor.local_tone = {strength} is not allowed: must be 0 to 1")
    value = np.asarray(value, np.float64)
    if strength == 0.0:
        return value
    lum = value @ LUMA if value.ndim == 3 else value
    log_l = np.log2(np.maximum(lum, FLOOR))
    base = guided_self(log_l, base_radius_px(*lum.shape[:2]), BASE_EPS)
    gain = np.minimum(2.0 ** (-strength * (base - math.log2(PIVOT))), MAX_GAIN)
    return np.clip(value * (gain[..., None] if value.ndim == 3 else gain), 0.0, 1.0)
