"""Synthetic IMU and magnetometer readings from a true trajectory, with IEEE-style noise terms.

Gyroscope: true body rates + angle random walk (white rate noise) + bias instability (a
first-order Gauss-Markov bias) + rate random walk. Accelerometer: the specific force ``a - g`` in
the body frame (so turns and accelerations load it as in flight) + velocity random walk + a
constant turn-on bias. Magnetometer: the earth's field in the body frame + white noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.flight import Trajectory
from horizon_bench.scenes.spec import SensorGradeSpec

# The earth's field in NED at mid-European latitudes, microtesla.
MAGNETIC_FIELD_NED_UT = np.array([20.9, 1.4, 43.8])


@dataclass(frozen=True)
class ImuReadings:
    """Readings at the trajectory's samples: gyro (rad/s), specific force (m/s^2), field (uT), body frame."""

    gyro_rps: np.ndarray
    accel_mps2: np.ndarray
    mag_ut: np.ndarray
    gyro_bias_rps: np.ndarray


def gauss_markov(gen: np.random.Generator, n: int, dt: float, sigma: float, tau: float) -> np.ndarray:
    """A stationary first-order Gauss-Markov process of std ``sigma`` and correlation time ``tau`` (s)."""
    if sigma == 0.0:
        return np.zeros(n)
    phi = math.exp(-dt / tau)
    drive = sigma * math.sqrt(1.0 - phi * phi)
    w = gen.standard_normal(n)
    x = np.empty(n)
    x[0] = sigma * w[0]
    # x[i] = phi x[i-1] + drive w[i], as a linear filter for speed.
    from scipy.signal import lfilter

    x[1:] = lfilter([drive], [1.0, -phi], w[1:], zi=[phi * x[0]])[0]
    return x


def synthesize(traj: Trajectory, grade: SensorGradeSpec, seed: int) -> ImuReadings:
    """IMU and magnetometer readings along ``traj``; every draw derives from ``seed``."""
    n = len(traj.t_s)
    dt = float(traj.t_s[1] - traj.t_s[0])
    fs = 1.0 / dt
    gyro = traj.body_rates_rps.copy()
    bias = np.zeros((n, 3))
    accel = traj.specific_force_mps2.copy()
    r_wb = traj.world_from_body()
    mag = np.einsum("nji,j->ni", r_wb, MAGNETIC_FIELD_NED_UT)
    for axis in range(3):
        g = rng(seed, "imu", "gyro", axis)
        bi = math.radians(grade.gyro_bias_instability_dph) / 3600.0
        bias[:, axis] = gauss_markov(g, n, dt, bi, grade.gyro_bias_tau_s)
        rrw = math.radians(grade.gyro_rrw_dps_per_s_rthz) * math.sqrt(dt)
        bias[:, axis] += np.cumsum(rrw * g.standard_normal(n))
        arw = math.radians(grade.gyro_arw_dps_rthz) * math.sqrt(fs)
        gyro[:, axis] += bias[:, axis] + arw * g.standard_normal(n)
        a = rng(seed, "imu", "accel", axis)
        accel[:, axis] += grade.accel_bias_mps2 * a.standard_normal() + grade.accel_vrw_mps2_rthz * math.sqrt(
            fs
        ) * a.standard_normal(n)
        m = rng(seed, "imu", "mag", axis)
        mag[:, axis] += grade.mag_noise_ut * m.standard_normal(n)
    return ImuReadings(gyro, accel, mag, bias)
