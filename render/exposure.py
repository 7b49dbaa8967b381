"""Auto-exposure: the camera meters each frame's own linear image and picks the EV that puts
the metered value at its target (``SensorSpec.exposure = "auto"``).

The meter reads the light on the sensor at 0 EV (luminance times vignetting, glare included), as
a camera's meter reads its sensor. Two modes, as cameras offer them:

- ``centre-weighted``: the mean weighted by ``exp(-rho^2 / (2 CENTRE_SIGMA^2))``, ``rho`` the
  distance from the image centre over the half-diagonal; aimed at ``meter_target`` (0.18: mid
  grey, the linear value whose tone-curve image a camera calls 18 % grey). A frame half bright sky
  and half darker ground puts the sky well above it and the ground below, with the sky's clipped
  share small unless the meter sees mostly ground.
- ``percentile``: the ``meter_percentile``-th percentile of the pixels aimed at ``meter_target``
  (e.g. the 99th at 0.9: highlight-protecting metering, which keeps the clipped share under 1 %).

The EV is ``log2(target / metered)``, clipped to ``[auto_min_ev, auto_max_ev]`` (a black frame
gets ``auto_max_ev``), rounded to a step of ``EV_STEP``, as a camera sets its exposure time and
gain in steps: the frame's own metered EV. (The step also makes the EV the same wherever the
frame was rendered, short of a meter reading within its last bits of a half-step: a renderer's
threads may add the same samples in another order, which moves the meter in its last bits. The
lagged EV below and the limits are not on the step.) With ``exposure_lag_s`` = tau > 0 the camera
follows it with a first-order lag, as a camera's auto-exposure loop does (:func:`lagged_ev`):
``EV_t = EV_{t-1} + (1 - exp(-dt / tau)) (EVmeter_t - EV_{t-1})``, ``dt`` the time since the
previous frame, ``EV_0 = EVmeter_0``; so a step in the scene's brightness is followed as
``1 - exp(-t / tau)``. Which frames are developed in which order is ``render.exposure_lag``'s.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from horizon_bench.scenes.spec import SensorSpec

EV_STEP = 1.0 / 1024.0

CENTRE_SIGMA = 0.4


@functools.lru_cache(maxsize=4)
def centre_weights(height: int, width: int) -> np.ndarray:
    """Centre-weighted metering weights (H, W), summing to 1 (read-only, kept per image size)."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    half_diag = 0.5 * math.hypot(width, height)
    rho2 = ((u - 0.5 * (width - 1)) ** 2 + (v - 0.5 * (height - 1)) ** 2) / half_diag**2
    w = np.exp(-rho2 / (2.0 * CENTRE_SIGMA**2))
    w /= w.sum()
    w.flags.writeable = False
    return w


def metered(signal_0ev: np.ndarray, sensor: SensorSpec) -> float:
    """The meter's reading of a frame's light on the sensor at 0 EV (H, W), in full-scale units."""
    if sensor.metering == "percentile":
        return float(np.percentile(signal_0ev, sensor.meter_percentile))
    return float(np.sum(centre_weights(*signal_0ev.shape) * signal_0ev))


def auto_ev(signal_0ev: np.ndarray, sensor: SensorSpec) -> float:
    """The EV the camera picks for this frame: the metered value at ``meter_target``, within the limits."""
    m = metered(signal_0ev, sensor)
    if not m > 0.0:
        return float(sensor.auto_max_ev)
    ev = round(math.log2(sensor.meter_target / m) / EV_STEP) * EV_STEP
    return float(np.clip(ev, sensor.auto_min_ev, sensor.auto_max_ev))


def lagged_ev(previous_ev: float | None, metered_ev: float, dt_s: float, sensor: SensorSpec) -> float:
    """The EV of a frame whose own metered EV is ``metered_ev`` when the previous frame, ``dt_s``
    seconds earlier, was exposed at ``previous_ev`` (None: the first frame, exposed at its meter),
    following the meter with the time constant ``sensor.exposure_lag_s`` (s), within the limits."""
    if previous_ev is None or sensor.exposure_lag_s <= 0.0:
        return float(np.clip(metered_ev, sensor.auto_min_ev, sensor.auto_max_ev))
    x = max(dt_s, 0.0) / sensor.exposure_lag_s
    # As weights, 1 - exp(-x) through expm1 (exact for small steps): a step much longer than tau
    # gives the meter's own EV exactly (weight 0 on the previous one), as an unlagged camera.
    ev = math.exp(-x) * previous_ev - math.expm1(-x) * metered_ev
    return float(np.clip(ev, sensor.auto_min_ev, sensor.auto_max_ev))
