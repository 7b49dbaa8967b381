import math

import numpy as np
import pytest
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.scenes.flight import GRAVITY_MPS2, fly
from horizon_bench.scenes.spec import FlightSpec, SegmentSpec, TurbulenceSpec, load_spec
from scipy.spatial.transform import Rotation

CALM = TurbulenceSpec(roll_rate_dps=0, pitch_rate_dps=0, yaw_rate_dps=0)
PLAN = [
    SegmentSpec(kind="straight", duration_s=5),
    SegmentSpec(kind="turn", duration_s=15, bank_deg=35),
    SegmentSpec(kind="climb", duration_s=8, climb_mps=4),
    SegmentSpec(kind="s-turn", duration_s=20, bank_deg=25, period_s=8),
    SegmentSpec(kind="climb", duration_s=8, climb_mps=-5),
]


@pytest.mark.parametrize("turbulence", [CALM, TurbulenceSpec(roll_rate_dps=8, pitch_rate_dps=4, yaw_rate_dps=2)])
def test_positions_velocities_accelerations_and_attitude_agree(turbulence):
    tr = fly(FlightSpec(segments=PLAN, turbulence=turbulence), 55.0, seed=3, lead_s=2.0)
    dt = tr.t_s[1] - tr.t_s[0]
    inner = slice(2, -2)
    vel_fd = np.gradient(tr.position_m, dt, axis=0)
    acc_fd = np.gradient(tr.velocity_mps, dt, axis=0)
    assert np.abs(vel_fd - tr.velocity_mps)[inner].max() < 1e-3
    assert np.abs(acc_fd - tr.acceleration_mps2)[inner].max() < 1e-2 * max(1.0, np.abs(tr.acceleration_mps2).max())
    # Body rates against finite differences of the attitude: R^T dR/dt = [w]x.
    r = Rotation.from_euler("ZYX", np.stack([tr.yaw_rad, tr.pitch_rad, tr.roll_rad], -1)).as_matrix()
    w_skew = np.einsum("nji,njk->nik", r, np.gradient(r, dt, axis=0))
    w_fd = np.stack([w_skew[:, 2, 1], w_skew[:, 0, 2], w_skew[:, 1, 0]], -1)
    assert np.abs(w_fd - tr.body_rates_rps)[inner].max() < 2e-3 * max(1.0, np.abs(tr.body_rates_rps).max())
    # Specific force is acceleration minus gravity, in the body frame.
    f_world = np.einsum("nij,nj->ni", r, tr.specific_force_mps2)
    np.testing.assert_allclose(f_world, tr.acceleration_mps2 - [0, 0, GRAVITY_MPS2], atol=1e-9)


def test_coordinated_turn_ties_bank_and_turn_rate():
    # Zero trim pitch: with the nose above the flight path the relation picks up a cos(pitch).
    spec = FlightSpec(
        speed_mps=30.0,
        trim_pitch_deg=0.0,
        segments=[SegmentSpec(kind="turn", duration_s=60, bank_deg=30)],
        turbulence=CALM,
    )
    tr = fly(spec, 60.0, seed=0)
    i = len(tr.t_s) // 2
    omega = np.gradient(np.unwrap(tr.yaw_rad), tr.t_s)[i]
    assert math.tan(tr.roll_rad[i]) == pytest.approx(30.0 * omega / GRAVITY_MPS2, rel=1e-6)
    assert math.degrees(tr.roll_rad[i]) == pytest.approx(30.0)
    # In a coordinated turn the specific force lies in the aircraft's plane of symmetry.
    f = tr.specific_force_mps2[i]
    assert abs(f[1]) < 1e-6 and np.linalg.norm(f) == pytest.approx(GRAVITY_MPS2 / math.cos(math.radians(30)), rel=1e-4)


def test_turbulence_is_seeded_and_band_limited():
    spec = FlightSpec(segments=[SegmentSpec(kind="straight", duration_s=200)])
    a = fly(spec, 200.0, seed=1)
    b = fly(spec, 200.0, seed=1)
    c = fly(spec, 200.0, seed=2)
    np.testing.assert_array_equal(a.roll_rad, b.roll_rad)
    assert not np.array_equal(a.roll_rad, c.roll_rad)
    p = a.body_rates_rps[:, 0]
    spectrum = np.abs(np.fft.rfft(p - p.mean())) ** 2
    freq = np.fft.rfftfreq(len(p), a.t_s[1] - a.t_s[0])
    bw = spec.turbulence.bandwidth_hz
    assert spectrum[freq > 4 * bw].sum() < 0.01 * spectrum[freq <= bw].sum()


def test_altitude_range_is_enforced():
    spec = FlightSpec(altitude_m=40.0, segments=[SegmentSpec(kind="climb", duration_s=30, climb_mps=-3)])
    with pytest.raises(InvalidParameterError, match=r"flight = 'altitude .* m at t = .* s'.*30-3000 m"):
        fly(spec, 30.0, seed=0)


def test_presets_fly_within_limits():
    for name in ("paper-plains", "aggressive"):
        s = load_spec(name)
        tr = fly(s.flight, s.duration_s, s.seed)
        assert 30.0 <= tr.altitude_m.min() and tr.altitude_m.max() <= 3000.0
    agg = fly(load_spec("aggressive").flight, 40.0, 0)
    assert np.degrees(np.abs(agg.body_rates_rps[:, 0])).max() > 60.0  # fast roll reversals


def test_segment_at_names_the_plans_segment_at_each_time():
    from horizon_bench.scenes.flight import segment_at
    from horizon_bench.scenes.spec import load_spec

    flight = load_spec("paper-plains").flight
    # The plan's own start times, added up here: 20 s straight, 30 s turn, 15 s straight, ...
    ends = np.cumsum([s.duration_s for s in flight.segments])
    t = np.arange(0.0, 2.0 * ends[-1], 0.125)  # twice the plan: it repeats
    kinds = segment_at(flight, t)
    for time, kind in zip(t, kinds, strict=True):
        k = int(np.searchsorted(ends, time % ends[-1], side="right"))
        assert kind == flight.segments[k].kind, (time, kind)
    assert set(kinds) == {"straight", "turn", "s-turn", "climb"}


def test_before_the_first_frame_the_aircraft_flies_straight():
    from horizon_bench.scenes.flight import segment_at
    from horizon_bench.scenes.spec import load_spec

    turn = SegmentSpec(kind="turn", duration_s=10.0, bank_deg=20.0)
    flight = load_spec("paper-plains").flight.model_copy(update={"segments": [turn]})
    assert list(segment_at(flight, np.array([-1.0, 0.0, 5.0]))) == ["straight", "turn", "turn"]
