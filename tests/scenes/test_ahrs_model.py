import math

import numpy as np
import pytest
from horizon_bench.scenes import ahrs_model
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.flight import fly
from horizon_bench.scenes.imu import synthesize
from horizon_bench.scenes.spec import (
    AhrsSpec,
    AxisErrorSpec,
    FlightSpec,
    MountSpec,
    SegmentSpec,
    SensorGradeSpec,
    TurbulenceSpec,
)
from scipy.spatial.transform import Rotation

CALM = TurbulenceSpec(roll_rate_dps=0, pitch_rate_dps=0, yaw_rate_dps=0)


def _traj(segments, duration=60.0, lead=30.0, turbulence=CALM):
    return fly(FlightSpec(segments=segments, turbulence=turbulence), duration, seed=5, lead_s=lead)


def test_output_model_bias_and_latency():
    tr = _traj([SegmentSpec(kind="s-turn", duration_s=60, bank_deg=30, period_s=10)])
    t = np.arange(0, 60, 0.125)
    spec = AhrsSpec(
        tier="custom",
        roll=AxisErrorSpec(bias_deg=2.0),
        pitch=AxisErrorSpec(bias_deg=-1.0),
        latency_s=0.1,
    )
    out = np.degrees(ahrs_model.ahrs_attitude(tr, spec, t, seed=1))
    late = np.degrees(np.stack(tr.attitude_at(t - 0.1), -1))
    np.testing.assert_allclose(out[:, 2] - late[:, 2], 2.0, atol=1e-9)
    np.testing.assert_allclose(out[:, 1] - late[:, 1], -1.0, atol=1e-9)
    now = np.degrees(np.stack(tr.attitude_at(t), -1))
    assert np.abs(out[:, 2] - 2.0 - now[:, 2]).max() > 1.0  # latency shows during the S-turns


def test_output_model_drift_statistics():
    tr = _traj([SegmentSpec(kind="straight", duration_s=3000)], duration=3000.0)
    t = np.arange(0, 3000, 0.125)
    spec = AhrsSpec(tier="custom", roll=AxisErrorSpec(drift_sigma_deg=2.0, drift_tau_s=20.0, noise_deg=0.5))
    err = np.degrees(ahrs_model.ahrs_attitude(tr, spec, t, seed=2))[:, 2] - np.degrees(tr.attitude_at(t)[2])
    assert np.std(err) == pytest.approx(math.hypot(2.0, 0.5), rel=0.15)
    lag = 160  # 20 s at 8 Hz: correlation of the drift part falls to exp(-1)
    rho = np.corrcoef(err[:-lag], err[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1) * 4.0 / 4.25, abs=0.12)


def test_gyro_noise_matches_angle_random_walk():
    tr = _traj([SegmentSpec(kind="straight", duration_s=100)], duration=100.0, lead=0.0)
    grade = SensorGradeSpec(gyro_arw_dps_rthz=0.05, gyro_bias_instability_dph=0.0, gyro_rrw_dps_per_s_rthz=0.0)
    imu = synthesize(tr, grade, seed=4)
    noise = imu.gyro_rps - tr.body_rates_rps
    assert np.degrees(noise.std(axis=0)) == pytest.approx([0.05 * math.sqrt(200.0)] * 3, rel=0.05)


def test_accelerometer_levelled_filter_errs_in_a_sustained_turn():
    # 12 s straight, then a 30 deg turn held for 12 s: the filters (pure-Python loops at 200 Hz)
    # are misled within a few seconds of the roll-in, so a longer flight would only cost time.
    tr = _traj(
        [SegmentSpec(kind="straight", duration_s=12), SegmentSpec(kind="turn", duration_s=12, bank_deg=30)],
        24.0,
        lead=2.0,
    )
    t = np.arange(0, 24, 0.125)
    truth = np.degrees(np.stack(tr.attitude_at(t), -1))
    for kind in ("ekf", "mahony"):
        est = np.degrees(ahrs_model.ahrs_attitude(tr, AhrsSpec(tier="good", model="filter", filter=kind), t, seed=3))
        err_roll = est[:, 2] - truth[:, 2]
        straight = (t > 3) & (t < 11)
        late_turn = t > 19
        assert np.abs(err_roll[straight]).max() < 0.5, kind
        # The filter takes the turn's specific force for gravity and levels towards it: the
        # estimated roll falls short of the true 30 deg bank.
        assert err_roll[late_turn].mean() < -3.0, kind


def test_misalignment_turns_the_mount():
    mis = MountSpec(yaw_deg=0.5, pitch_deg=-0.4, roll_deg=0.2)
    cal = Mount(yaw_deg=27.5)
    true = ahrs_model.true_mount(cal, mis)
    # The calibrated mount turned by the misalignment in the body frame, composed by scipy.
    expected = Rotation.from_euler("ZYX", [0.5, -0.4, 0.2], degrees=True) * Rotation.from_euler("Z", 27.5, degrees=True)
    got = Rotation.from_euler("ZYX", [true.yaw_deg, true.pitch_deg, true.roll_deg], degrees=True)
    np.testing.assert_allclose(got.as_matrix(), expected.as_matrix(), atol=1e-12)


def test_tiers_order_by_quality():
    tr = _traj(
        [SegmentSpec(kind="s-turn", duration_s=120, bank_deg=20, period_s=20)], 120.0, turbulence=TurbulenceSpec()
    )
    t = np.arange(0, 120, 0.125)
    truth = np.stack(tr.attitude_at(t), -1)
    mae = {}
    for tier in ("good", "typical", "poor"):
        est = ahrs_model.ahrs_attitude(tr, AhrsSpec(tier=tier), t, seed=8)
        mae[tier] = float(np.degrees(np.abs(est[:, 1:] - truth[:, 1:])).mean())
    assert mae["good"] < mae["typical"] < mae["poor"]
