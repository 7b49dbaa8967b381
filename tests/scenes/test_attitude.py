import math

import numpy as np
import pytest
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.scenes.attitude import (
    BODY_FROM_CAMERA_FORWARD,
    Attitude,
    Mount,
    camera_down,
    down_in_body,
    euler_from_matrix,
    world_down_in_camera,
    world_from_body,
)
from horizon_bench.scenes.horizon import flat_horizon_line
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

angles = st.floats(-179.0, 179.0)


@given(angles, st.floats(-89.0, 89.0), angles)
def test_world_from_body_matches_scipy(yaw, pitch, roll):
    expected = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix()
    got = world_from_body(math.radians(yaw), math.radians(pitch), math.radians(roll))
    np.testing.assert_allclose(got, expected, atol=1e-12)


@given(angles, st.floats(-89.0, 89.0), angles)
def test_euler_round_trip_matches_scipy(yaw, pitch, roll):
    r = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix()
    got = np.degrees(euler_from_matrix(r))
    expected = Rotation.from_matrix(r).as_euler("ZYX", degrees=True)
    np.testing.assert_allclose(got, expected, atol=1e-7)


def test_vectorized_rotations():
    yaw = np.radians([0.0, 10.0, -40.0])
    r = world_from_body(yaw, yaw / 2, -yaw)
    assert r.shape == (3, 3, 3)
    for i in range(3):
        np.testing.assert_allclose(r[i], world_from_body(yaw[i], yaw[i] / 2, -yaw[i]), atol=1e-15)


def test_forward_camera_axes():
    # camera x = body y (right wing), camera y = body z (down), camera z = body x (forward)
    np.testing.assert_array_equal(BODY_FROM_CAMERA_FORWARD @ [1, 0, 0], [0, 1, 0])
    np.testing.assert_array_equal(BODY_FROM_CAMERA_FORWARD @ [0, 1, 0], [0, 0, 1])
    np.testing.assert_array_equal(BODY_FROM_CAMERA_FORWARD @ [0, 0, 1], [1, 0, 0])


def test_mount_matches_scipy():
    m = Mount(yaw_deg=-27.5, pitch_deg=3.0, roll_deg=1.0)
    expected = Rotation.from_euler("ZYX", [-27.5, 3.0, 1.0], degrees=True).as_matrix() @ BODY_FROM_CAMERA_FORWARD
    np.testing.assert_allclose(m.body_from_camera(), expected, atol=1e-14)


def test_level_flight_horizon_through_principal_point():
    line = flat_horizon_line(camera_down(Attitude(37.0, 0.0, 0.0), Mount()))
    assert line.d == pytest.approx(0.0, abs=1e-15)
    assert line.roll_deg == pytest.approx(0.0, abs=1e-12)
    assert (line.nx, line.ny) == pytest.approx((0.0, 1.0))  # ground is below: +v


def test_pitch_up_puts_horizon_below_centre():
    line = flat_horizon_line(camera_down(Attitude(0.0, 5.0, 0.0), Mount()))
    assert line.pitch_deg == pytest.approx(5.0, abs=1e-12)
    assert line.d == pytest.approx(math.tan(math.radians(5.0)))  # y > 0 is below the centre


def test_right_wing_down_roll_tilts_horizon():
    line = flat_horizon_line(camera_down(Attitude(0.0, 0.0, 20.0), Mount()))
    assert line.roll_deg == pytest.approx(20.0, abs=1e-12)
    # The right half of the image (x > 0) sees the horizon higher (y < 0).
    x = 0.3
    y = (line.d - line.nx * x) / line.ny
    assert y < 0


def test_side_camera_sees_roll_as_pitch():
    # A camera looking out of the right wing sees a right-wing-down roll as the horizon rising
    # in its image, like a pitch-down for a forward camera.
    line = flat_horizon_line(camera_down(Attitude(0.0, 0.0, 10.0), Mount(yaw_deg=90.0)))
    assert line.pitch_deg == pytest.approx(-10.0, abs=1e-9)
    assert line.roll_deg == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("field", ["yaw_deg", "pitch_deg", "roll_deg"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_angles_are_refused(field, bad):
    kwargs = {"yaw_deg": 0.0, "pitch_deg": 0.0, "roll_deg": 0.0, field: bad}
    with pytest.raises(InvalidParameterError, match=f"attitude.{field}"):
        Attitude(**kwargs)
    with pytest.raises(InvalidParameterError, match=f"mount.{field}"):
        Mount(**kwargs)


@given(angles, st.floats(-89.0, 89.0), angles)
def test_down_in_body_is_the_last_row_of_r_wb(yaw, pitch, roll):
    r = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix()
    np.testing.assert_allclose(down_in_body(math.radians(pitch), math.radians(roll)), r.T @ [0, 0, 1], atol=1e-12)
    m = Mount(yaw_deg=20.0, pitch_deg=-3.0)
    np.testing.assert_allclose(
        camera_down(Attitude(yaw, pitch, roll), m), world_down_in_camera(r, m.body_from_camera()), atol=1e-12
    )
