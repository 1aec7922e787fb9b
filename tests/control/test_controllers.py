"""Position controllers (57), (46), SMC, FT and the ablations; the eq (3) map and its guards."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.control import functions as fn
from offboard_fxt.control.config import SLIDING_MODE_NAMES, Limits, default_gains
from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.frames import euler_zyx_to_quat, quat_to_euler_zyx
from offboard_fxt.types import Reference, VehicleState

M, G = 2.0, 9.8
LIM = Limits().as_array()
no_deadline = settings(deadline=None, max_examples=60)
big = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


def _eq3_forward(u1, phi, theta, psi):
    # eq (1) without disturbance: the acceleration the thrust produces (excluding gravity)
    a = u1 / M
    return np.array([
        a * (math.cos(phi) * math.sin(theta) * math.cos(psi) + math.sin(phi) * math.sin(psi)),
        a * (math.cos(phi) * math.sin(theta) * math.sin(psi) - math.sin(phi) * math.cos(psi)),
        a * math.cos(phi) * math.cos(theta) - G,
    ])


@no_deadline
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-5, 5), st.floats(-math.pi, math.pi))
def test_eq3_inversion_reproduces_the_virtual_control_when_no_guard_is_active(ux, uy, uz, psi):
    # GIVEN a virtual control U small enough that neither guard acts
    u1, phi, theta, ux_used, uy_used, uz_used, sat = fn.thrust_map(ux, uy, uz, psi, M, G, LIM)
    if sat:
        return
    # THEN feeding (u1, phi_d, theta_d, psi_d) through eq (1) gives U back
    np.testing.assert_allclose(_eq3_forward(u1, phi, theta, psi), [ux, uy, uz], atol=1e-9)
    assert (ux_used, uy_used, uz_used) == (ux, uy, uz)


LIM_FLIGHT = Limits(max_total_tilt_rad=math.radians(35.0)).as_array()
LIM_DECOUPLED = np.append(LIM_FLIGHT, 1.0)


def _tilt(phi, theta):
    return math.acos(math.cos(phi) * math.cos(theta))


@no_deadline
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-7, 7), st.floats(-math.pi, math.pi))
def test_decoupled_tilt_never_exceeds_the_coupled_one_and_keeps_the_vertical_thrust(ux, uy, uz, psi):
    """GIVEN any virtual control WHEN mapped with the tilt decoupled and without THEN the
    decoupled tilt is never steeper, the thrust's vertical component is m (U_z + g) in both (the
    total-tilt guard keeps the vertical too), and at or above hover (U_z >= 0) both maps are the
    same to the bit (the decoupling only acts while the thrust is below hover)."""
    c = fn.thrust_map(ux, uy, uz, psi, M, G, LIM_FLIGHT)
    d = fn.thrust_map(ux, uy, uz, psi, M, G, LIM_DECOUPLED)
    assert _tilt(d[1], d[2]) <= _tilt(c[1], c[2]) + 1e-12
    for u1, phi, theta, *_, uz_used, _sat in (c, d):
        assert u1 * math.cos(phi) * math.cos(theta) == pytest.approx(M * (uz_used + G), rel=1e-9)
    if uz >= 0.0:
        assert c == d


def test_decoupled_tilt_is_the_horizontal_demand_over_g_while_the_thrust_is_below_hover():
    """GIVEN 0.5 m/s^2 sideways and U_z = -5 m/s^2 (a landing loop easing off at the ground's
    stop) WHEN mapped THEN coupled eq (3) tilts atan(0.5 / 4.8) = 5.9 deg, decoupled atan(0.5 /
    9.8) = 2.9 deg, with the same vertical thrust m 4.8 N, and the horizontal acceleration it
    realises, reported as used, is 0.5 x 4.8 / 9.8."""
    c = fn.thrust_map(0.0, 0.5, -5.0, 0.0, M, G, LIM_FLIGHT)
    d = fn.thrust_map(0.0, 0.5, -5.0, 0.0, M, G, LIM_DECOUPLED)
    assert _tilt(c[1], c[2]) == pytest.approx(math.atan(0.5 / 4.8), rel=1e-12)
    assert _tilt(d[1], d[2]) == pytest.approx(math.atan(0.5 / 9.8), rel=1e-12)
    assert d[0] * math.cos(d[1]) * math.cos(d[2]) == pytest.approx(M * 4.8, rel=1e-12)
    assert (d[3], d[4], d[5]) == (0.0, pytest.approx(0.5 * 4.8 / 9.8, rel=1e-12), -5.0)
    assert not d[6]
    np.testing.assert_allclose(_eq3_forward(d[0], d[1], d[2], 0.0), [0.0, d[4], -5.0], atol=1e-12)


def test_decoupled_total_tilt_guard_holds_at_exactly_35_degrees():
    # GIVEN a 20 m/s^2 sideways demand with the thrust below hover, decoupled
    u1, phi, theta, *_, sat = fn.thrust_map(20.0, 0.0, -4.0, 0.0, M, G, LIM_DECOUPLED)
    # THEN the total tilt is the flight limit to the last bits, and the guard reports it
    assert _tilt(phi, theta) == pytest.approx(math.radians(35.0), abs=1e-12) and sat


def test_the_loop_option_hands_the_decoupling_to_the_law_and_is_off_in_the_papers_loop():
    from offboard_fxt.control.config import LoopOptions

    assert LoopOptions().tilt_decouple is False and LoopOptions().ideal
    assert not LoopOptions(tilt_decouple=True).ideal
    for on in (False, True):
        ctl = make_position_controller("fxt", mass_kg=M, g_m_s2=G, loop=LoopOptions(tilt_decouple=on),
                                       limits=Limits(max_total_tilt_rad=math.radians(35.0)))
        assert ctl._lim.shape == ((6,) if on else (5,))
        if on:
            assert ctl._lim[5] == 1.0


def test_uz_guard_keeps_uz_at_exactly_minus_0_8_g():
    # GIVEN a strong downward demand U_z = -100 m/s^2
    u1, phi, theta, _, _, uz, sat = fn.thrust_map(0.0, 0.0, -100.0, 0.0, M, G, LIM)
    # THEN U_z is raised to -0.8 g, so the thrust is m * 0.2 g and stays positive
    assert uz == -0.8 * G
    assert u1 == pytest.approx(M * 0.2 * G, rel=1e-12)
    assert sat


def test_tilt_guard_clips_desired_roll_and_pitch_to_exactly_35_degrees():
    # GIVEN a demand that needs about 78 deg of pitch and of roll
    _, phi, theta, _, _, _, sat = fn.thrust_map(50.0, 0.0, 0.0, 0.0, M, G, LIM)
    assert theta == math.radians(35.0) and sat
    _, phi, theta, _, _, _, sat = fn.thrust_map(0.0, 50.0, 0.0, 0.0, M, G, LIM)
    assert phi == -math.radians(35.0) and sat


def test_tilt_guard_keeps_the_vertical_thrust_so_a_large_horizontal_demand_does_not_climb():
    # GIVEN a 50 m/s^2 horizontal demand (about 78 deg) with U_z = 0
    u1, phi, theta, *_ = fn.thrust_map(50.0, 0.0, 0.0, 0.0, M, G, LIM)
    # THEN pitch is clipped to 35 deg AND the thrust's vertical component is exactly m g
    assert theta == math.radians(35.0)
    assert u1 * math.cos(phi) * math.cos(theta) == pytest.approx(M * G, rel=1e-12)
    # (the unclipped magnitude m |U + g e3| = 102 N would have climbed at 3.9 g)
    assert u1 == pytest.approx(M * G / math.cos(math.radians(35.0)), rel=1e-12)


def test_per_angle_tilt_guard_allows_48_degrees_of_total_tilt_and_the_total_guard_does_not():
    # GIVEN a diagonal demand that saturates both angles
    _, phi, theta, *_ = fn.thrust_map(50.0, -50.0, 0.0, 0.0, M, G, LIM)
    total = math.degrees(math.acos(math.cos(phi) * math.cos(theta)))
    assert total == pytest.approx(47.9, abs=0.1)
    # WHEN the total-tilt guard is set to 35 deg
    lim = Limits(max_total_tilt_rad=math.radians(35.0)).as_array()
    u1, phi, theta, ux, uy, uz, sat = fn.thrust_map(50.0, -50.0, 0.0, 0.0, M, G, lim)
    # THEN the thrust vector is tilted exactly 35 deg, in the demanded direction, vertical kept
    assert math.acos(math.cos(phi) * math.cos(theta)) == pytest.approx(math.radians(35.0), abs=1e-12)
    assert math.hypot(ux, uy) == pytest.approx(G * math.tan(math.radians(35.0)), rel=1e-12)
    assert ux == pytest.approx(-uy) and uz == 0.0 and sat
    assert u1 == pytest.approx(M * G / math.cos(math.radians(35.0)), rel=1e-12)


def test_total_tilt_guard_is_off_by_default():
    assert Limits().max_total_tilt_rad is None
    assert Limits().as_array()[4] == math.inf


def test_thrust_guards_clip_to_exactly_the_configured_values():
    lim = Limits(thrust_min_n=5.0, thrust_max_n=30.0).as_array()
    u1, *_, sat = fn.thrust_map(0.0, 0.0, 50.0, 0.0, M, G, lim)
    assert u1 == 30.0 and sat
    lim = Limits(thrust_min_n=12.0, thrust_max_n=30.0).as_array()
    u1, *_, sat = fn.thrust_map(0.0, 0.0, -0.5 * G, 0.0, M, G, lim)
    assert u1 == 12.0 and sat


def test_controller_reports_saturation_and_the_clipped_attitude():
    # GIVEN an FxT controller 10 m away in x, at rest
    c = make_position_controller("fxt", mass_kg=M, g_m_s2=G)
    st_ = VehicleState(0.0, [-10.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    cmd = c.update(0.0, st_, Reference(0.0, [0.0, 0.0, 0.0]))
    # THEN the pitch command is the 35 deg guard and the command says it is saturated
    _, pitch, _ = quat_to_euler_zyx(cmd.q_wxyz)
    assert pitch == pytest.approx(math.radians(35.0), abs=1e-12)
    assert cmd.saturated and cmd.valid


@no_deadline
@given(st.sampled_from(SLIDING_MODE_NAMES), big, big, big, big)
def test_every_law_gives_a_finite_output_for_any_finite_input(name, e, de, ddr, dhat):
    kind = fn.KIND_BY_NAME[name]
    for loop in ("position", "attitude"):
        g = fn.gains_array(kind, default_gains(name, loop))
        acc, s = fn.channel_law(kind, g, e, de, ddr, dhat)
        assert math.isfinite(acc) and math.isfinite(s)
        # AND at an exact zero error (the singular point of (46))
        acc, s = fn.channel_law(kind, g, 0.0, de, ddr, dhat)
        assert math.isfinite(acc) and math.isfinite(s)


@no_deadline
@given(st.sampled_from(SLIDING_MODE_NAMES), st.lists(st.floats(-1e3, 1e3), min_size=9, max_size=9),
       st.floats(-math.pi, math.pi), st.floats(-1.4, 1.4))
def test_every_position_controller_commands_finite_in_range_attitude_and_thrust(name, v, yaw, tilt):
    # GIVEN any finite state and reference
    c = make_position_controller(name, mass_kg=M, g_m_s2=G)
    state = VehicleState(0.0, v[0:3], v[3:6], euler_zyx_to_quat(tilt, -tilt, yaw))
    ref = Reference(0.0, v[6:9], yaw_rad=yaw)
    for t in (0.0, 0.004, 0.008):
        cmd = c.update(t, VehicleState(t, state.pos_enu_m, state.vel_enu_m_s, state.q_wxyz), ref)
        # THEN the command is flyable: finite, unit quaternion, thrust >= 0, tilt within 35 deg
        assert cmd.valid and cmd.is_finite()
        assert np.linalg.norm(cmd.q_wxyz) == pytest.approx(1.0)
        assert cmd.thrust_n >= 0.0
        roll, pitch, _ = quat_to_euler_zyx(cmd.q_wxyz)
        assert abs(roll) <= math.radians(35) + 1e-12 and abs(pitch) <= math.radians(35) + 1e-12


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_state_gives_an_invalid_command_never_a_nan(bad):
    c = make_position_controller("fxt", mass_kg=M, g_m_s2=G)
    cmd = c.update(0.0, VehicleState(0.0, [bad, 0, 0], [0, 0, 0]), Reference(0.0, [0, 0, 1]))
    assert not cmd.valid
    assert cmd.is_finite()


def test_fxt_at_rest_on_the_reference_commands_hover():
    # GIVEN the vehicle exactly on a hover reference with no disturbance estimate
    c = make_position_controller("fxt", mass_kg=M, g_m_s2=G)
    cmd = c.update(0.0, VehicleState(0.0, [1, 2, 3], [0, 0, 0]), Reference(0.0, [1, 2, 3], yaw_rad=0.4))
    # THEN it commands level attitude at the reference yaw and thrust m g
    assert cmd.thrust_n == pytest.approx(M * G)
    roll, pitch, yaw = quat_to_euler_zyx(cmd.q_wxyz)
    assert (roll, pitch) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert yaw == pytest.approx(0.4)


def test_fxt_virtual_control_matches_eq_57_written_out_by_hand():
    # GIVEN one channel with e = 0.3, e' = -0.2, chi_d'' = 0.1, dhat = 0.05 (default gains)
    g = default_gains("fxt")
    e, de, ddr, dhat = 0.3, -0.2, 0.1, 0.05
    psi = math.copysign(abs(e) ** (1 - g.b), e)          # delta < |e| < 1 branch of (51)
    dpsi = (1 - g.b) * abs(e) ** (-g.b)
    s = de + g.c1 * psi + g.c2 * e
    reach = (g.k1 * abs(s) ** (1 - g.br) * math.tanh(s / g.eps) + g.k2 * s
             + g.k3 * math.tanh(s / g.eps))
    expect = ddr - dhat - (g.c1 * dpsi + g.c2) * de - reach
    acc, s_k = fn.channel_law(fn.KIND_FXT, fn.gains_array(fn.KIND_FXT, g), e, de, ddr, dhat)
    assert s_k == pytest.approx(s, rel=1e-14)
    assert acc == pytest.approx(expect, rel=1e-14)


def test_ft_law_matches_its_section_11_form():
    g = default_gains("ft")
    e, de = 0.3, -0.2
    s = e + math.copysign(abs(de) ** g.p_over_q, de) / g.bf
    expect = -(g.bf / g.p_over_q) * math.copysign(abs(de) ** (2 - g.p_over_q), de) - g.k * np.sign(s) - g.q * s
    acc, s_k = fn.channel_law(fn.KIND_FT, fn.gains_array(fn.KIND_FT, g), e, de, 0.0, 0.0)
    assert s_k == pytest.approx(s) and acc == pytest.approx(expect)


def test_tanh_ablations_differ_from_their_sign_laws_only_in_the_switching_term():
    for sign_name, tanh_name in (("smc", "smc-tanh"), ("ft", "ft-tanh")):
        ks, kt = fn.KIND_BY_NAME[sign_name], fn.KIND_BY_NAME[tanh_name]
        g = fn.gains_array(ks, default_gains(sign_name))
        gains = default_gains(sign_name)
        a_s, s1 = fn.channel_law(ks, g, 0.01, 0.0, 0.0, 0.0)
        a_t, s2 = fn.channel_law(kt, g, 0.01, 0.0, 0.0, 0.0)
        assert s1 == s2
        assert a_t - a_s == pytest.approx(gains.k * (np.sign(s1) - math.tanh(s1 / gains.eps)))


def test_observer_in_the_controller_estimates_a_constant_disturbance_through_the_applied_thrust():
    # GIVEN an FxT controller flying a point mass whose attitude follows the command at once,
    # with a constant disturbance d the controller does not know, at 250 Hz
    from offboard_fxt.frames import quat_to_rotmat

    d = np.array([0.3, -0.2, 1.0])
    c = make_position_controller("fxt", mass_kg=M, g_m_s2=G)
    p, v, q = np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0])
    ref = Reference(0.0, [0, 0, 0])
    dt = 0.004
    for k in range(1500):
        t = k * dt
        cmd = c.update(t, VehicleState(t, p, v, q), ref)
        q = cmd.q_wxyz
        acc = cmd.thrust_n / M * quat_to_rotmat(q)[:, 2] - [0, 0, G] + d
        for _ in range(4):  # plant at 1 ms with the command held
            v = v + 0.001 * acc
            p = p + 0.001 * v
    # THEN after 3 Tp the estimate equals d within 2 % (the plant moves between samples while
    # the thrust direction used by the observer is a two-sample average)
    np.testing.assert_allclose(c.diagnostics.dhat_enu_m_s2, d, rtol=0.02, atol=0.005)
    # AND the vehicle holds the reference within 1 cm
    assert np.linalg.norm(p) < 0.01
