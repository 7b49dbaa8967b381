"""Flight trajectories at the IMU rate: coordinated turns, climbs, S-turns and turbulence.

The flight plan sets a commanded bank angle and climb rate; segments blend into each other with a
quintic smoothstep over ``transition_s`` so that rates and accelerations stay continuous. A
coordinated turn ties bank and turn rate by ``tan(phi) = V omega / g``. Turbulence adds seeded,
band-limited random attitude rates that relax back to the plan. Velocities, accelerations and
body rates are computed analytically, so they agree with the positions and angles they belong to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.attitude import world_from_body
from horizon_bench.scenes.lines import wrap_rad
from horizon_bench.scenes.spec import FlightSpec, SegmentSpec

GRAVITY_MPS2 = 9.80665
ALTITUDE_RANGE_M = (30.0, 3000.0)


@dataclass(frozen=True)
class Trajectory:
    """Sampled flight: times (s), NED position (m), velocity (m/s), acceleration (m/s^2),
    attitude (rad), body rates p, q, r (rad/s) and specific force in the body frame (m/s^2)."""

    t_s: np.ndarray
    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray
    yaw_rad: np.ndarray
    pitch_rad: np.ndarray
    roll_rad: np.ndarray
    body_rates_rps: np.ndarray
    specific_force_mps2: np.ndarray

    @property
    def altitude_m(self) -> np.ndarray:
        return -self.position_m[:, 2]

    def world_from_body(self) -> np.ndarray:
        return world_from_body(self.yaw_rad, self.pitch_rad, self.roll_rad)

    def attitude_at(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(yaw, pitch, roll) in radians linearly interpolated at times ``t_s`` (yaw wrapped to (-pi, pi])."""
        yaw = np.interp(t_s, self.t_s, np.unwrap(self.yaw_rad))
        return wrap_rad(yaw), np.interp(t_s, self.t_s, self.pitch_rad), np.interp(t_s, self.t_s, self.roll_rad)

    def index_of(self, t_s: np.ndarray) -> np.ndarray:
        """Sample indices at times ``t_s`` (which must lie on the IMU grid)."""
        dt = self.t_s[1] - self.t_s[0]
        return np.rint((np.asarray(t_s) - self.t_s[0]) / dt).astype(int)


def _smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quintic smoothstep and its derivative on [0, 1] (zero first and second derivative at the ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x * x), 30 * x * x * (1 - x) ** 2


def _target(seg: SegmentSpec | None, t0: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Commanded bank (rad), its rate, climb rate (m/s) and its rate for a segment begun at ``t0``."""
    zero = np.zeros_like(t)
    if seg is None or seg.kind == "straight":
        return zero, zero, zero, zero
    if seg.kind == "turn":
        return zero + math.radians(seg.bank_deg), zero, zero, zero
    if seg.kind == "climb":
        return zero, zero, zero + seg.climb_mps, zero
    w = 2 * math.pi / seg.period_s  # s-turn: bank swings left and right
    b = math.radians(seg.bank_deg)
    return b * np.sin(w * (t - t0)), b * w * np.cos(w * (t - t0)), zero, zero


def _schedule(spec: FlightSpec, t_end: float) -> list[tuple[float, SegmentSpec]]:
    """Segments with their start times, the plan repeated until it covers ``t_end``."""
    out, t0 = [], 0.0
    total = sum(s.duration_s for s in spec.segments)
    repeats = max(1, math.ceil(t_end / total)) if total > 0 else 1
    for _ in range(repeats):
        for seg in spec.segments:
            out.append((t0, seg))
            t0 += seg.duration_s
    return out


def segment_at(spec: FlightSpec, t_s: np.ndarray) -> np.ndarray:
    """The kind of the flight plan's segment (``straight``, ``turn``, ``s-turn``, ``climb``) flown
    at each time ``t_s`` (s from the first frame; the plan repeats when it is shorter than the
    flight; before t = 0 the aircraft flies straight, as ``commanded_profile`` has it). A segment's
    first ``spec.transition_s`` blend in from the one before it."""
    t = np.asarray(t_s, float)
    if not spec.segments:
        return np.full(t.shape, "straight", dtype=object)
    plan = _schedule(spec, float(np.max(t, initial=0.0)) + 1e-9)
    starts = np.array([t0 for t0, _ in plan])
    kinds = np.array([seg.kind for _, seg in plan], dtype=object)
    at = kinds[np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(plan) - 1)]
    return np.where(t < 0.0, "straight", at).astype(object)


def commanded_profile(spec: FlightSpec, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bank (rad), bank rate (rad/s), climb rate (m/s), climb acceleration (m/s^2) at times ``t``.

    Before t = 0 the aircraft flies straight and level; each segment blends in from the previous
    one's command (continued past its end) over ``spec.transition_s``.
    """
    bank, dbank, climb, dclimb = (np.zeros_like(t) for _ in range(4))
    prev: tuple[SegmentSpec | None, float] = (None, 0.0)
    big_t = spec.transition_s
    for t0, seg in _schedule(spec, float(t[-1])):
        sel = t >= t0
        if not sel.any():
            break
        ts = t[sel]
        p = _target(prev[0], prev[1], ts)
        q = _target(seg, t0, ts)
        s, ds = _smoothstep((ts - t0) / big_t)
        ds = ds / big_t
        for out, i in ((bank, 0), (dbank, 1), (climb, 2), (dclimb, 3)):
            out[sel] = p[i] + s * (q[i] - p[i])
        dbank[sel] += ds * (q[0] - p[0])
        dclimb[sel] += ds * (q[2] - p[2])
        prev = (seg, t0)
    return bank, dbank, climb, dclimb


def _cumtrapz(y: np.ndarray, dt: float) -> np.ndarray:
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * dt, axis=0)
    return out


def _turbulence(spec: FlightSpec, n: int, dt: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Angle perturbations (n, 3: yaw, pitch, roll, rad) and their exact time derivatives."""
    # Imported here, not with the module: scipy.signal brings scipy.stats and more (0.6 s of CPU),
    # and most processes that import this module (detectors, scoring, render workers of the
    # analytic renderer) never fly.
    from scipy import signal

    tb = spec.turbulence
    sigmas = np.radians([tb.yaw_rate_dps, tb.pitch_rate_dps, tb.roll_rate_dps])
    nyquist = 0.5 / dt
    sos = signal.butter(2, min(tb.bandwidth_hz / nyquist, 0.99), output="sos")
    delta = np.zeros((n, 3))
    ddelta = np.zeros((n, 3))
    for axis, name in enumerate(("yaw", "pitch", "roll")):
        if sigmas[axis] == 0.0:
            continue
        white = rng(seed, "turbulence", name).standard_normal(n)
        rate = signal.sosfiltfilt(sos, white)
        rate *= sigmas[axis] / max(float(np.std(rate)), 1e-12)
        # d(delta)/dt = rate - delta / tau, integrated with the trapezoidal rule.
        a = 1.0 / tb.recovery_s
        k = (1 - 0.5 * a * dt) / (1 + 0.5 * a * dt)
        c = 0.5 * dt / (1 + 0.5 * a * dt)
        x = np.zeros(n)
        x[1:] = signal.lfilter([c, c], [1.0, -k], rate)[1:] - c * rate[0] * k ** np.arange(1, n)
        delta[:, axis] = x
        ddelta[:, axis] = rate - a * x
    return delta, ddelta


def fly(spec: FlightSpec, duration_s: float, seed: int, lead_s: float = 0.0) -> Trajectory:
    """The trajectory from ``-lead_s`` to ``duration_s`` at ``spec.imu_rate_hz``.

    ``lead_s`` gives filters and latencies some flight before the first frame.
    """
    dt = 1.0 / spec.imu_rate_hz
    n_lead = math.ceil(lead_s * spec.imu_rate_hz)
    n = n_lead + round(duration_s * spec.imu_rate_hz) + 1
    t = (np.arange(n) - n_lead) * dt
    v = spec.speed_mps
    bank_c, dbank_c, climb, dclimb = commanded_profile(spec, t)
    omega = GRAVITY_MPS2 * np.tan(bank_c) / v
    course = math.radians(spec.heading_deg) + _cumtrapz(omega, dt)
    gamma = np.arcsin(np.clip(climb / v, -1, 1))
    dgamma = dclimb / (v * np.cos(gamma))
    cg, sg, cc, sc = np.cos(gamma), np.sin(gamma), np.cos(course), np.sin(course)
    vel = v * np.stack([cg * cc, cg * sc, -sg], -1)
    acc = v * np.stack([-sg * dgamma * cc - cg * sc * omega, -sg * dgamma * sc + cg * cc * omega, -cg * dgamma], -1)
    pos = _cumtrapz(vel, dt)
    pos[:, 2] -= spec.altitude_m
    pos -= pos[n_lead] * [1.0, 1.0, 0.0]  # the first frame is over the origin
    alt = -pos[:, 2]
    lo, hi = ALTITUDE_RANGE_M
    if alt.min() < lo or alt.max() > hi:
        i = int(np.argmin(alt) if alt.min() < lo else np.argmax(alt))
        raise InvalidParameterError(
            "flight", f"altitude {alt[i]:.0f} m at t = {t[i]:.1f} s", f"the flight must stay within {lo:g}-{hi:g} m"
        )
    delta, ddelta = _turbulence(spec, n, dt, seed)
    yaw = course + delta[:, 0]
    pitch = gamma + math.radians(spec.trim_pitch_deg) + delta[:, 1]
    roll = bank_c + delta[:, 2]
    dyaw = omega + ddelta[:, 0]
    dpitch = dgamma + ddelta[:, 1]
    droll = dbank_c + ddelta[:, 2]
    # Euler rates to body rates for R = Rz(yaw) Ry(pitch) Rx(roll).
    sp, cp, sr, cr = np.sin(pitch), np.cos(pitch), np.sin(roll), np.cos(roll)
    rates = np.stack([droll - dyaw * sp, dpitch * cr + dyaw * cp * sr, -dpitch * sr + dyaw * cp * cr], -1)
    r_wb = world_from_body(yaw, pitch, roll)
    f_world = acc - np.array([0.0, 0.0, GRAVITY_MPS2])
    f_body = np.einsum("nji,nj->ni", r_wb, f_world)
    return Trajectory(t, pos, vel, acc, wrap_rad(yaw), pitch, roll, rates, f_body)
