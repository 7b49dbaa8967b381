"""The AHRS output a detector is given: named error tiers, an output-level error model, and a
filter-in-the-loop model that runs a real attitude filter (the ``ahrs`` package) on synthetic IMU
readings.

Both models return the AHRS attitude at each frame time. Latency means the output at a frame is
the estimate of the attitude ``latency_s`` earlier. A fixed camera-to-body misalignment is not in
the AHRS output: it makes the true camera mount differ from the calibrated one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from horizon_bench.core.seeding import rng
from horizon_bench.scenes.attitude import Mount, euler_from_matrix, ypr_matrix
from horizon_bench.scenes.flight import Trajectory
from horizon_bench.scenes.imu import MAGNETIC_FIELD_NED_UT, gauss_markov, synthesize
from horizon_bench.scenes.lines import wrap_rad
from horizon_bench.scenes.spec import AhrsSpec, AxisErrorSpec, MountSpec, SensorGradeSpec
from scipy.spatial.transform import Rotation

AXES = ("yaw", "pitch", "roll")


@dataclass(frozen=True)
class AhrsTier:
    """A complete AHRS parameter set."""

    yaw: AxisErrorSpec
    pitch: AxisErrorSpec
    roll: AxisErrorSpec
    latency_s: float
    misalignment: MountSpec
    sensors: SensorGradeSpec


def _axis(bias: float, drift: float, tau: float, noise: float) -> AxisErrorSpec:
    return AxisErrorSpec(bias_deg=bias, drift_sigma_deg=drift, drift_tau_s=tau, noise_deg=noise)


TIERS: dict[str, AhrsTier] = {
    "good": AhrsTier(
        yaw=_axis(0.5, 0.5, 120.0, 0.05),
        pitch=_axis(0.2, 0.2, 60.0, 0.03),
        roll=_axis(0.2, 0.2, 60.0, 0.03),
        latency_s=0.005,
        misalignment=MountSpec(yaw_deg=0.1, pitch_deg=-0.1, roll_deg=0.05),
        sensors=SensorGradeSpec(
            gyro_arw_dps_rthz=0.003,
            gyro_bias_instability_dph=1.0,
            gyro_rrw_dps_per_s_rthz=1e-5,
            accel_vrw_mps2_rthz=0.0005,
            accel_bias_mps2=0.002,
            mag_noise_ut=0.1,
        ),
    ),
    "typical": AhrsTier(
        yaw=_axis(2.0, 1.5, 60.0, 0.2),
        pitch=_axis(0.8, 0.8, 30.0, 0.1),
        roll=_axis(0.8, 0.8, 30.0, 0.1),
        latency_s=0.02,
        misalignment=MountSpec(yaw_deg=0.3, pitch_deg=-0.4, roll_deg=0.2),
        sensors=SensorGradeSpec(),
    ),
    "poor": AhrsTier(
        yaw=_axis(6.0, 4.0, 60.0, 0.5),
        pitch=_axis(2.5, 2.5, 20.0, 0.3),
        roll=_axis(2.5, 2.5, 20.0, 0.3),
        latency_s=0.06,
        misalignment=MountSpec(yaw_deg=1.0, pitch_deg=-1.2, roll_deg=0.8),
        sensors=SensorGradeSpec(
            gyro_arw_dps_rthz=0.05,
            gyro_bias_instability_dph=50.0,
            gyro_rrw_dps_per_s_rthz=1e-3,
            accel_vrw_mps2_rthz=0.01,
            accel_bias_mps2=0.1,
            mag_noise_ut=1.0,
        ),
    ),
    # Calibrated on the paper-plains preset at its seed so that the AHRS-only horizon errs about
    # as the paper measured (3.95 deg mean absolute roll error and 6.79 deg pitch error here; the
    # paper: 4.01 and 6.75). Mostly biases, as from a mounting or airframe offset, but part is
    # slow drift, so other seeds spread (3.4-4.5 and 5.8-6.8 deg for seeds 1-3). In the rig's
    # cameras, turned 27.5 deg left and right, a pitch bias shows partly as a line roll error
    # of opposite sign in the two cameras, and a roll bias partly as a pitch error.
    "paper-like": AhrsTier(
        yaw=_axis(3.0, 1.5, 60.0, 0.3),
        pitch=_axis(-6.9, 1.0, 40.0, 0.3),
        roll=_axis(4.8, 1.0, 40.0, 0.3),
        latency_s=0.03,
        misalignment=MountSpec(yaw_deg=0.5, pitch_deg=-0.5, roll_deg=0.3),
        sensors=SensorGradeSpec(
            gyro_arw_dps_rthz=0.02,
            gyro_bias_instability_dph=20.0,
            gyro_rrw_dps_per_s_rthz=3e-4,
            accel_vrw_mps2_rthz=0.005,
            accel_bias_mps2=0.05,
            mag_noise_ut=0.5,
        ),
    ),
}
_ZERO_TIER = AhrsTier(_axis(0, 0, 30, 0), _axis(0, 0, 30, 0), _axis(0, 0, 30, 0), 0.0, MountSpec(), SensorGradeSpec())


def resolve(spec: AhrsSpec) -> AhrsTier:
    """The tier's parameters with the spec's own fields laid over them (``custom`` starts at zero)."""
    base = _ZERO_TIER if spec.tier == "custom" else TIERS[spec.tier]
    return AhrsTier(
        yaw=spec.yaw or base.yaw,
        pitch=spec.pitch or base.pitch,
        roll=spec.roll or base.roll,
        latency_s=base.latency_s if spec.latency_s is None else spec.latency_s,
        misalignment=spec.misalignment or base.misalignment,
        sensors=spec.sensors or base.sensors,
    )


def true_mount(calibrated: Mount, misalignment: MountSpec) -> Mount:
    """The actual mount: the calibrated one turned by the misalignment (body frame, degrees)."""
    m = ypr_matrix(*np.radians([misalignment.yaw_deg, misalignment.pitch_deg, misalignment.roll_deg]))
    c = ypr_matrix(*np.radians([calibrated.yaw_deg, calibrated.pitch_deg, calibrated.roll_deg]))
    yaw, pitch, roll = np.degrees(euler_from_matrix(m @ c))
    return Mount(float(yaw), float(pitch), float(roll))


def output_model(traj: Trajectory, tier: AhrsTier, frame_t_s: np.ndarray, seed: int) -> np.ndarray:
    """AHRS (yaw, pitch, roll) in radians at frame times, shape (frames, 3): the attitude
    ``latency_s`` earlier plus per-axis bias, Gauss-Markov drift and white noise."""
    truth = np.stack(traj.attitude_at(frame_t_s - tier.latency_s), -1)
    dt = float(traj.t_s[1] - traj.t_s[0])
    idx = traj.index_of(frame_t_s)
    out = truth.copy()
    for k, name in enumerate(AXES):
        ax: AxisErrorSpec = getattr(tier, name)
        g = rng(seed, "ahrs", "output", name)
        drift = gauss_markov(g, len(traj.t_s), dt, math.radians(ax.drift_sigma_deg), ax.drift_tau_s)[idx]
        noise = math.radians(ax.noise_deg) * g.standard_normal(len(frame_t_s))
        out[:, k] += math.radians(ax.bias_deg) + drift + noise
    out[:, 0] = wrap_rad(out[:, 0])
    out[:, 1] = np.clip(out[:, 1], -math.pi / 2, math.pi / 2)
    out[:, 2] = wrap_rad(out[:, 2])
    return out


def run_filter(traj: Trajectory, sensors: SensorGradeSpec, seed: int, kind: str = "ekf") -> np.ndarray:
    """Run an attitude filter from the ``ahrs`` package over synthetic IMU readings.

    Returns (yaw, pitch, roll) in radians at every trajectory sample. ``ekf`` fuses gyroscope,
    accelerometer and magnetometer; ``mahony`` and ``madgwick`` run in IMU-only mode, so their
    yaw drifts like an unaided gyro's.
    """
    from ahrs.filters import EKF, Madgwick, Mahony

    imu = synthesize(traj, sensors, seed)
    fs = 1.0 / float(traj.t_s[1] - traj.t_s[0])
    # The ahrs package's NED filters expect the accelerometer to read +g on the down axis when
    # level, i.e. minus the specific force.
    acc = -imu.accel_mps2
    r0 = traj.world_from_body()[0]
    q0 = Rotation.from_matrix(r0).as_quat(scalar_first=True)
    if kind == "ekf":
        f = EKF(
            gyr=imu.gyro_rps,
            acc=acc,
            mag=imu.mag_ut,
            frequency=fs,
            frame="NED",
            magnetic_ref=MAGNETIC_FIELD_NED_UT,
            q0=q0,
        )
    elif kind == "mahony":
        f = Mahony(gyr=imu.gyro_rps, acc=acc, frequency=fs, q0=q0)
    elif kind == "madgwick":
        f = Madgwick(gyr=imu.gyro_rps, acc=acc, frequency=fs, q0=q0)
    else:
        raise ValueError(f"unknown filter {kind!r}")
    r = Rotation.from_quat(np.asarray(f.Q), scalar_first=True).as_matrix()
    return np.stack(euler_from_matrix(r), -1)


def filter_model(traj: Trajectory, tier: AhrsTier, frame_t_s: np.ndarray, seed: int, kind: str) -> np.ndarray:
    """AHRS (yaw, pitch, roll) in radians at frame times from the filter in the loop, with latency."""
    est = run_filter(traj, tier.sensors, seed, kind)
    t = frame_t_s - tier.latency_s
    yaw = wrap_rad(np.interp(t, traj.t_s, np.unwrap(est[:, 0])))
    return np.stack([yaw, np.interp(t, traj.t_s, est[:, 1]), np.interp(t, traj.t_s, est[:, 2])], -1)


def ahrs_attitude(traj: Trajectory, spec: AhrsSpec, frame_t_s: np.ndarray, seed: int) -> np.ndarray:
    """The AHRS output at frame times under the spec's model, (frames, 3) radians (yaw, pitch, roll)."""
    tier = resolve(spec)
    if spec.model == "filter":
        return filter_model(traj, tier, frame_t_s, seed, spec.filter)
    return output_model(traj, tier, frame_t_s, seed)
