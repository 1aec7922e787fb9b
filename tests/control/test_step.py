"""The one control step: tilt limited once, thrust model, lift-off gate, finite outputs; and the
loop options it flies with (the controller's thrust lag, prediction and rate limits) seen through
it."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt import frames
from offboard_fxt.control.config import make_loop_options
from offboard_fxt.control.controllers import FxtPositionController
from offboard_fxt.control.factory import make_observer
from offboard_fxt.control.functions import thrust_map
from offboard_fxt.control.robust import ThrustLag
from offboard_fxt.control.step import (
    Q_NORM_TOL,
    ControlStep,
    LiftOffGate,
    StepConfig,
    thrust_tilt_rad,
    tilt_of,
)
from offboard_fxt.types import Reference, VehicleState

MASS, G = 2.0, 9.81
TILT = math.radians(35.0)


def _step(config=None, controller="fxt", loop=None):
    """The paper's configuration (default gains and observer, ideal loop unless ``loop``)."""
    paper = dict(gains={}, observer={}) if controller != "pid" else dict(gains={})
    return ControlStep.for_vehicle(controller, mass_kg=MASS, g_m_s2=G, hover_thrust=0.5,
                                   max_tilt_deg=35.0, config=config,
                                   loop=loop if loop is not None else {}, **paper)


def _state(t=0.0, p=(0.0, 0.0, 1.0), v=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0)):
    return VehicleState(t, p, v, q)


def test_reference_5m_away_on_both_axes_gives_exactly_the_tilt_limit_keeping_vertical_thrust():
    """GIVEN the x500 case of the tilt bug: 2 kg, reference 5 m away in x and y, 35 deg limit
    WHEN one step runs
    THEN the commanded total tilt is exactly 35 deg and the vertical thrust is m (U_z + g) =
    19.62 N (before: 47.9 deg from the per-angle clip, then 23.9 N vertical after the
    supervisor re-tilted keeping |T|: +22 % and a climb)."""
    step = _step()
    st0 = _state()
    ref = Reference(0.0, (5.0, 5.0, 1.0))
    step.reset(st0, ref)
    out = step.update(_state(0.02), Reference(0.02, (5.0, 5.0, 1.0)))
    assert out.valid and out.guard_saturated and out.saturated
    assert out.tilt_rad() == pytest.approx(TILT, abs=1e-12)
    u_z = out.diagnostics.u[2]
    vertical_n = out.thrust_n * math.cos(out.tilt_rad())
    # the sent thrust went through the normalized model and back: rounding only
    assert vertical_n == pytest.approx(MASS * (u_z + G), rel=1e-12)
    assert abs(u_z) < 0.05  # no height error, dhat ~0 after one tick: vertical ~ m g
    assert out.thrust_n == pytest.approx(MASS * (u_z + G) / math.cos(TILT), rel=1e-12)
    # it leans towards the reference (north-east): body up has equal +x and +y components
    z_b = frames.quat_to_rotmat(out.q_wxyz)[:, 2]
    assert z_b[0] == pytest.approx(z_b[1], rel=1e-9) and z_b[0] > 0


def test_thrust_map_total_tilt_mode_ignores_the_per_angle_clip_and_paper_mode_keeps_it():
    """GIVEN U = (30, 30, 0) m/s^2 at yaw 0
    WHEN eq (3) runs with the total-tilt limit (flight) and without it (paper)
    THEN flight: total tilt == 35 deg, vertical thrust m g; paper: roll and pitch clipped to
    35 deg each (47.9 deg total), vertical thrust still m g."""
    lim_flight = np.array([TILT, -0.8, 0.0, math.inf, TILT])
    u1, phi, theta, *_ , sat = thrust_map(30.0, 30.0, 0.0, 0.0, MASS, G, lim_flight)
    q = frames.euler_zyx_to_quat(phi, theta, 0.0)
    assert sat and tilt_of(q) == pytest.approx(TILT, abs=1e-12)
    assert u1 * math.cos(tilt_of(q)) == pytest.approx(MASS * G, rel=1e-12)
    lim_paper = np.array([TILT, -0.8, 0.0, math.inf, math.inf])
    u1, phi, theta, *_ , sat = thrust_map(30.0, 30.0, 0.0, 0.0, MASS, G, lim_paper)
    assert sat and abs(phi) == pytest.approx(TILT, abs=1e-15) and theta == pytest.approx(TILT, abs=1e-15)
    q = frames.euler_zyx_to_quat(phi, theta, 0.0)
    assert math.degrees(tilt_of(q)) == pytest.approx(47.9, abs=0.05)
    assert u1 * math.cos(tilt_of(q)) == pytest.approx(MASS * G, rel=1e-12)


def test_thrust_is_normalized_by_the_hover_model_and_clamped_to_its_range():
    """GIVEN hover thrust 0.5 for 2 kg (m g -> 0.5) WHEN the vehicle is far below the reference
    THEN the sent thrust is clamped to thr_max = 1.0 = 2 m g exactly and flagged."""
    step = _step()
    step.reset(_state(), Reference(0.0, (0.0, 0.0, 1.0)))
    out = step.update(_state(0.02), Reference(0.02, (0.0, 0.0, 1.0)))
    assert out.thrust_norm == pytest.approx(out.thrust_n / (MASS * G) * 0.5, rel=1e-12)
    out = step.update(_state(0.04), Reference(0.04, (0.0, 0.0, 50.0)))
    assert out.thrust_norm == 1.0 and out.thrust_n == pytest.approx(2 * MASS * G, rel=1e-12)
    assert out.saturated


def test_default_step_passes_the_controller_command_through_unchanged():
    """GIVEN a bare controller and a step without thrust model or options
    WHEN both get the same inputs THEN the step's attitude and thrust are the controller's,
    bit for bit (the paper's discrete study reproduces to the digit)."""
    def ctrl():
        return FxtPositionController(mass_kg=MASS, g_m_s2=G, observer=make_observer())

    bare, step = ctrl(), ControlStep(ctrl(), None, warm_up=False)
    s0, r0 = _state(), Reference(0.0, (0.3, -0.2, 1.5))
    bare.reset(s0, r0)
    step.reset(s0, r0)
    for k in range(1, 30):
        s = _state(0.004 * k, (0.01 * k, 0.0, 1.0), (0.1, 0.0, 0.0))
        r = Reference(0.004 * k, (0.3, -0.2, 1.5))
        c = bare.update(s.t_s, s, r)
        o = step.update(s, r)
        assert np.array_equal(c.q_wxyz, o.q_wxyz) and c.thrust_n == o.thrust_n
        assert o.thrust_norm is None
        assert np.array_equal(o.diagnostics.khat, step.controller.observer.khat)


def test_thrust_rate_limit_bounds_each_change_exactly():
    """GIVEN the loop's thrust rate limit at 10 N/s (10 / (m g) hover thrusts per second) at
    50 Hz WHEN the reference jumps 3 m up THEN every sent thrust differs from the previous one by
    at most 0.2 N, exactly 0.2 N while limited, and the step reports the limit."""
    step = _step(loop=make_loop_options({"thrust_rate_max": 10.0 / (MASS * G)}))
    step.reset(_state(), Reference(0.0, (0.0, 0.0, 1.0)))
    prev = step.update(_state(0.02), Reference(0.02, (0.0, 0.0, 1.0))).thrust_n
    for k in range(2, 12):
        out = step.update(_state(0.02 * k), Reference(0.02 * k, (0.0, 0.0, 4.0)))
        assert abs(out.thrust_n - prev) <= 0.2 + 1e-9
        if out.rate_limited:
            assert out.thrust_n - prev == pytest.approx(0.2, abs=1e-9)
        prev = out.thrust_n
    assert out.rate_limited


def test_tilt_rate_limit_bounds_the_thrust_axis_motion_and_keeps_heading():
    """GIVEN the loop's tilt rate limit of 1 rad/s at 50 Hz and yaw 0.5 rad WHEN the reference
    jumps 5 m sideways THEN body up moves at most 0.02 rad per tick (exactly while limited), the
    tilt never exceeds 35 deg and the heading is the reference's."""
    step = _step(loop=make_loop_options({"tilt_rate_max_rad_s": 1.0}))
    step.reset(_state(), Reference(0.0, (0.0, 0.0, 1.0), yaw_rad=0.5))
    z_prev = frames.quat_to_rotmat(step.update(_state(0.02), Reference(0.02, (0.0, 0.0, 1.0), yaw_rad=0.5)).q_wxyz)[:, 2]
    limited_ticks = 0
    for k in range(2, 40):
        out = step.update(_state(0.02 * k), Reference(0.02 * k, (5.0, 0.0, 1.0), yaw_rad=0.5))
        z = frames.quat_to_rotmat(out.q_wxyz)[:, 2]
        ang = math.acos(min(1.0, float(z @ z_prev)))
        assert ang <= 0.02 + 1e-9
        if out.rate_limited:
            assert ang == pytest.approx(0.02, abs=1e-9)
            limited_ticks += 1
        assert out.tilt_rad() <= TILT + 1e-9
        # a rate limit shapes the setpoint; it is not a saturation of the law or the link
        assert out.saturated == (out.guard_saturated or out.thrust_clamped)
        assert frames.quat_to_euler_zyx(out.q_wxyz)[2] == pytest.approx(0.5, abs=1e-9)
        z_prev = z
    assert limited_ticks > 0


class _Recording(FxtPositionController):
    """The FxT law recording what the lift-off gate tells it."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.frozen: list[bool] = []

    def freeze_adaptation(self, frozen):
        self.frozen.append(frozen)


def _recording_step(config):
    from offboard_fxt.link.thrust import ThrustModel

    c = _Recording(mass_kg=MASS, g_m_s2=G, observer=make_observer())
    return ControlStep(c, ThrustModel(MASS, G, 0.5, 0.12, 1.0), config, warm_up=False)


def test_thrust_lag_gives_the_observer_the_first_order_response_of_the_sent_thrust():
    """GIVEN the loop's 50 ms thrust lag and steps 20 ms apart
    WHEN the third step runs THEN the thrust the controller takes as applied is the first sent
    one over the first interval (the lag starts at the initial command, hover), then
    T_sent1 + (T_app - T_sent1) e^(-dt/tau) exactly, with its exact mean over the interval."""
    step = _step(loop=make_loop_options({"thrust_lag_s": 0.05}))
    ctrl = step.controller
    step.reset(_state(), Reference(0.0, (0.0, 0.0, 1.0)))
    t0_n = MASS * G
    o1 = step.update(_state(0.02), Reference(0.02, (0.0, 0.0, 1.0)))
    assert ctrl._lag.applied_n == t0_n  # nothing sent before: the initial (hover) command
    step.update(_state(0.04), Reference(0.04, (0.0, 0.0, 3.0)))
    a = math.exp(-0.02 / 0.05)
    t1 = o1.thrust_cmd_n
    assert ctrl._lag.applied_n == pytest.approx(t1 + (t0_n - t1) * a, rel=1e-12)
    # the same lag alone: the mean the observer integrates is the exact integral of the response
    lag = ThrustLag(0.05, 0.0, t0_n)
    lag.push(0.0, t1)
    mean = lag.advance(0.02)
    assert lag.applied_n == pytest.approx(t1 + (t0_n - t1) * a, rel=1e-12)
    assert mean == pytest.approx(t1 + (t0_n - t1) * 0.05 * (1.0 - a) / 0.02, rel=1e-12)


def test_liftoff_gate_holds_reference_time_and_freezes_adaptation_until_liftoff():
    """GIVEN a lift-off gate WHEN the vehicle reports on-ground for 1 s then lifted off at 1.0 s
    THEN the reference time is 0 until then and counts from 1.0 s after (latched), and the
    controller is told freeze(True) once, then freeze(False) once."""
    step = _recording_step(StepConfig(liftoff=LiftOffGate()))
    step.reset(_state(10.0), Reference(10.0, (0.0, 0.0, 0.0)), lifted_off=False)
    assert step.controller.frozen == [True]
    for t in (10.0, 10.5, 10.98):
        assert step.reference_time_s(t, lifted_off=False) == 0.0
        step.update(_state(t), Reference(t, (0.0, 0.0, 0.0)), lifted_off=False)
    assert step.reference_time_s(11.0, lifted_off=True) == 0.0
    step.update(_state(11.0), Reference(11.0, (0.0, 0.0, 0.0)), lifted_off=True)
    assert step.controller.frozen == [True, False]
    assert step.reference_time_s(12.5, lifted_off=False) == pytest.approx(1.5)  # latched


def test_without_gate_reference_time_counts_from_reset_and_no_hook_is_called():
    """GIVEN the default config WHEN told on-ground THEN nothing is held or frozen."""
    step = _recording_step(StepConfig())
    step.reset(_state(3.0), Reference(3.0, (0.0, 0.0, 1.0)), lifted_off=False)
    step.update(_state(3.5), Reference(3.5, (0.0, 0.0, 1.0)), lifted_off=False)
    assert step.reference_time_s(4.25, lifted_off=False) == pytest.approx(1.25)
    assert step.controller.frozen == []


def test_prediction_over_the_delay_at_hover_is_exactly_constant_velocity():
    """GIVEN the loop's prediction, no observer, hover thrust sent, level, and a 0.1 s delay at
    2 m/s east WHEN the step runs THEN the controller's position error is the predicted one
    (+0.2 m: the predicted acceleration is exactly zero at hover) and the horizon is reported."""
    from offboard_fxt.control.step import flight_controller
    from offboard_fxt.link.thrust import ThrustModel

    tm = ThrustModel(MASS, G, 0.5, 0.12, 1.0)
    ctrl = flight_controller("fxt", mass_kg=MASS, g_m_s2=G, max_tilt_rad=TILT, thrust=tm,
                             loop=make_loop_options({"predict": True}))
    ctrl.observer = None
    step = ControlStep(ctrl, tm, warm_up=False)
    assert step.predicts
    s = _state(0.0, (1.0, 0.0, 1.0), (2.0, 0.0, 0.0))
    step.reset(s, Reference(0.0, (1.0, 0.0, 1.0)))
    out = step.update(_state(0.02, (1.0, 0.0, 1.0), (2.0, 0.0, 0.0)), Reference(0.12, (1.0, 0.0, 1.0)),
                      delay_s=0.1)
    assert out.diagnostics.e[0] == pytest.approx(0.2, abs=1e-12)
    assert out.diagnostics.e[1] == 0.0 and out.diagnostics.e[2] == pytest.approx(0.0, abs=1e-12)
    assert out.diagnostics.predicted_by_s == 0.1
    # without the delay nothing is predicted
    out0 = step.update(_state(0.04, (1.0, 0.0, 1.0), (2.0, 0.0, 0.0)), Reference(0.04, (1.0, 0.0, 1.0)))
    assert out0.diagnostics.predicted_by_s == 0.0


def test_options_are_validated_with_the_field_named():
    """GIVEN bad loop option values THEN each is refused with its field in the message."""
    with pytest.raises(ValueError, match="thrust_rate_max"):
        make_loop_options({"thrust_rate_max": -1.0})
    with pytest.raises(ValueError, match="tilt_rate_max_rad_s"):
        make_loop_options({"tilt_rate_max_rad_s": math.inf})
    with pytest.raises(ValueError, match="thrust_lag_s"):
        make_loop_options({"thrust_lag_s": math.nan})
    with pytest.raises(ValueError, match="tau_s"):
        ThrustLag(math.nan, 0.0, 1.0)


_F = st.floats(-1e4, 1e4, allow_nan=False)
_STEP = _step(loop=make_loop_options({"thrust_rate_max": 50.0 / (MASS * G), "tilt_rate_max_rad_s": 3.0}))
_PLAIN = _step()


@settings(max_examples=200, deadline=None)
@given(st.lists(_F, min_size=9, max_size=9), st.lists(st.floats(-1, 1), min_size=4, max_size=4),
       st.lists(_F, min_size=3, max_size=3), st.floats(-10, 10), st.booleans())
def test_any_finite_input_gives_a_finite_bounded_setpoint_or_an_invalid_flag(x, qv, a, yaw, limited):
    """Property: for any finite state and reference, the output is either flagged invalid or a
    unit quaternion tilted at most 35 deg with a normalized thrust in the thrust model's range
    ([0.1, 1.0]: the floor 0.2 of the weight at hover 0.5) and finite diagnostics."""
    qn = np.asarray(qv)
    q = qn / np.linalg.norm(qn) if np.linalg.norm(qn) > 1e-3 else np.array([1.0, 0.0, 0.0, 0.0])
    step = _STEP if limited else _PLAIN
    s0 = VehicleState(0.0, x[0:3], x[3:6], q)
    step.reset(s0, Reference(0.0, x[6:9]))
    for k in (1, 2):
        out = step.update(VehicleState(0.02 * k, x[0:3], x[3:6], q),
                          Reference(0.02 * k, x[6:9], acc_enu_m_s2=a, yaw_rad=yaw))
        if not out.valid:
            continue
        assert np.all(np.isfinite(out.q_wxyz)) and abs(np.linalg.norm(out.q_wxyz) - 1) < 1e-9
        assert out.tilt_rad() <= TILT + 1e-9
        assert 0.1 - 1e-12 <= out.thrust_norm <= 1.0 and math.isfinite(out.thrust_n)
        d = out.diagnostics
        assert all(np.all(np.isfinite(v)) for v in (d.e, d.de, d.s, d.dhat, d.khat, d.u))


@settings(max_examples=200, deadline=None)
@given(st.floats(-30, 30), st.floats(-30, 30), st.floats(-7, 30), st.floats(-3.1, 3.1))
def test_eq3_tilt_is_the_thrust_tilt_and_is_limited_to_exactly_the_limit(ux, uy, uz, yaw):
    """Property: eq (3) in flight mode commands the tilt of the thrust vector U + g e3 (the one
    notion mission check uses) when under the limit, and exactly the limit, vertical thrust kept,
    when over it."""
    lim = np.array([TILT, -0.8, 0.0, math.inf, TILT])
    u1, phi, theta, *_, sat = thrust_map(ux, uy, uz, yaw, MASS, G, lim)
    tilt = tilt_of(frames.euler_zyx_to_quat(phi, theta, yaw))
    need = float(thrust_tilt_rad(np.array([ux, uy, max(uz, -0.8 * G)]), G))
    if need <= TILT:
        # the tilt is read back through acos(R22): near zero that resolves ~sqrt(eps) = 1.5e-8 rad
        assert tilt == pytest.approx(need, abs=3e-8)
    else:
        assert sat and tilt == pytest.approx(TILT, abs=1e-9)
    assert u1 * math.cos(tilt) == pytest.approx(MASS * (max(uz, -0.8 * G) + G), rel=1e-9)


def _hover_run(bad_tick=None, bad_q=None, skip=None):
    """Ten steps of the robust loop at 50 Hz beside a 0.3 m offset; at ``bad_tick`` the state's
    quaternion is ``bad_q``; tick ``skip`` is not handed over at all. Returns the outputs by tick
    (None for the skipped one)."""
    step = ControlStep.from_vehicle("x500")
    ref = Reference(0.0, (0.3, 0.0, 1.0))
    outs = []
    for k in range(10):
        q = bad_q if k == bad_tick else (1.0, 0.0, 0.0, 0.0)
        outs.append(None if k == skip else step.update(_state(0.02 * k, q=q), ref))
    return outs


@pytest.mark.parametrize("bad_q", [(1.1, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (math.nan, 0.0, 0.0, 0.0)],
                         ids=["scaled", "zero", "nan"])
def test_a_state_quaternion_off_unit_length_is_refused_and_moves_nothing(bad_q):
    """GIVEN the robust loop hovering beside its reference WHEN one state carries a quaternion off
    unit length (scaled 1.1: read as is it tilted every thrust direction the observer computes;
    zero: read as level) THEN that tick is invalid (do not send) and every later output is the one
    of a run where that state never came (bit for bit: the step did not move)."""
    clean = _hover_run(skip=4)
    hit = _hover_run(bad_tick=4, bad_q=bad_q)
    assert all(o.valid for o in clean if o is not None)
    assert not hit[4].valid and all(o.valid for k, o in enumerate(hit) if k != 4)
    for a, b in zip(clean[5:], hit[5:], strict=True):
        assert a.thrust_n == b.thrust_n and np.array_equal(a.q_wxyz, b.q_wxyz)


def test_the_quaternion_tolerance_is_exactly_1e_3_of_unit_length():
    """The limit is configuration: 1e-3 (ArduPilot's for the quaternions it is sent); a state
    0.9 of it off unit length is flown, 1.1 of it is refused."""
    assert Q_NORM_TOL == 1e-3
    for scale, ok in ((1 + 0.9e-3, True), (1 - 0.9e-3, True), (1 + 1.1e-3, False), (1 - 1.1e-3, False)):
        step = ControlStep.from_vehicle("x500")
        out = step.update(_state(0.0, q=(scale, 0.0, 0.0, 0.0)), Reference(0.0, (0.0, 0.0, 1.0)))
        assert out.valid is ok, scale


def test_a_state_time_going_back_is_an_error_naming_reset_and_a_repeated_time_is_flown():
    """GIVEN a step that flew states up to t = 0.1 s WHEN it is handed t = 0.05 s THEN a ValueError
    says time must not go back and to call reset() (before: the fused velocity held its last
    output until the clock passed 0.1 s again, the observer integrated nothing, every output
    valid: 0.5 s back cost 0.33 m); the same time twice is flown; after reset() the old time is."""
    step = ControlStep.from_vehicle("x500")
    ref = Reference(0.0, (0.0, 0.0, 1.0))
    for k in range(6):
        step.update(_state(0.02 * k), ref)
    assert step.update(_state(0.1), ref).valid
    with pytest.raises(ValueError, match=r"before the last state's 0\.1 s.*call reset\(\)"):
        step.update(_state(0.05), ref)
    step.reset(_state(0.05), ref)
    assert step.update(_state(0.07), ref).valid
