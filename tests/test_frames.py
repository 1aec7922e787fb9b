"""Frame conversions: round trips and agreement with mavlink.md section 4."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from offboard_fxt import frames as fr

angles = st.floats(-math.pi, math.pi, allow_nan=False)


def test_world_vector_ned_to_enu_swaps_north_east_and_flips_down():
    # GIVEN a point 1 m north, 2 m east, 3 m down
    # THEN in ENU it is 2 m east, 1 m north, 3 m below
    np.testing.assert_allclose(fr.ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    np.testing.assert_allclose(fr.enu_to_ned(fr.ned_to_enu([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])


@given(angles, st.floats(-1.5, 1.5), angles)
def test_attitude_conversion_round_trips_and_matches_rotation_matrices(r, p, y):
    # GIVEN a random attitude FRD->NED
    q_ned = fr.euler_zyx_to_quat(r, p, y)
    # WHEN converted to ENU/FLU and back
    q_enu = fr.q_ned_frd_to_enu_flu(q_ned)
    back = fr.q_enu_flu_to_ned_frd(q_enu)
    # THEN the round trip is exact (up to the sign of the quaternion)
    np.testing.assert_allclose(fr.quat_to_rotmat(back), fr.quat_to_rotmat(q_ned), atol=1e-12)
    # AND R_ENU<-FLU = T R_NED<-FRD B
    T = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])
    B = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(fr.quat_to_rotmat(q_enu), T @ fr.quat_to_rotmat(q_ned) @ B, atol=1e-12)
    # AND the Euler relations of mavlink.md hold (away from gimbal lock)
    r2, p2, y2 = fr.quat_to_euler_zyx(q_enu)
    assert math.isclose(r2, r, abs_tol=1e-9) or abs(abs(r2 - r) - 2 * math.pi) < 1e-9
    assert math.isclose(p2, -p, abs_tol=1e-9)
    assert abs(fr.wrap_pi(y2 - (math.pi / 2 - y))) < 1e-9


def test_nose_north_level_in_ned_is_yaw_pi_over_2_in_enu():
    q_ned = fr.euler_zyx_to_quat(0.0, 0.0, 0.0)  # facing north
    _, _, yaw_enu = fr.quat_to_euler_zyx(fr.q_ned_frd_to_enu_flu(q_ned))
    assert math.isclose(yaw_enu, math.pi / 2, abs_tol=1e-12)
    assert math.isclose(fr.yaw_enu_to_ned(fr.yaw_ned_to_enu(0.3)), 0.3, abs_tol=1e-12)


@given(angles, st.floats(-1.5, 1.5), angles)
def test_rotmat_quat_round_trip(r, p, y):
    q = fr.quat_normalize(fr.euler_zyx_to_quat(r, p, y))
    np.testing.assert_allclose(fr.rotmat_to_quat(fr.quat_to_rotmat(q)), q, atol=1e-9)


@given(st.floats(-100, 100), st.floats(-100, 100))
def test_unwrap_near_returns_the_closest_equivalent_angle(a, prev):
    u = fr.unwrap_near(a, prev)
    assert abs(u - prev) <= math.pi + 1e-9
    assert abs(fr.wrap_pi(u - a)) < 1e-9


def test_body_rate_frd_to_flu_flips_y_and_z():
    np.testing.assert_allclose(fr.frd_to_flu([0.1, 0.2, 0.3]), [0.1, -0.2, -0.3])


@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4), angles)
def test_roll_pitch_of_the_thrust_axis_inverts_the_attitude_at_its_yaw(r, p, y):
    # GIVEN an attitude whose thrust axis points up (roll and pitch within 80 deg)
    z = fr.body_up_enu(fr.euler_zyx_to_quat(r, p, y))
    # THEN the roll and pitch of that axis at the same yaw are the attitude's own
    r2, p2 = fr.roll_pitch_of_axis(*z, y)
    assert math.isclose(r2, r, abs_tol=1e-9) and math.isclose(p2, p, abs_tol=1e-9)
