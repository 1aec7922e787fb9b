"""The flight safeguards of the observer and the loop (control/robust.py, observer_robust_rhs,
control/tuning.py): each is off by default (the paper's laws), and each does what it says."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.control.config import LoopOptions, ObserverParams, make_loop_options
from offboard_fxt.control.controllers import FxtPositionController
from offboard_fxt.control.functions import observer_rhs, observer_robust_rhs
from offboard_fxt.control.observer import AdaptiveObserver
from offboard_fxt.control.robust import (
    AxisLag,
    DisturbanceLead,
    ThrustLag,
    VelocityFilter,
    limit_tilt_rate,
    rate_limit,
)
from offboard_fxt.control.tuning import ALPHA_MAX, check_local_gain, flight_gains
from offboard_fxt.types import Reference, VehicleState

NO_SAFEGUARDS = np.array([0.0, math.inf, math.inf])


@settings(max_examples=200, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(0.0, 50.0))
def test_robust_rhs_without_safeguards_is_the_papers_observer_bit_for_bit(sigma, khat):
    """GIVEN any sigma and khat WHEN the safeguards are off THEN (dhat, khat') equal eq (22)-(23)
    exactly (the paper study must not move by one digit)."""
    op = ObserverParams().as_array()
    assert observer_robust_rhs(sigma, khat, op, NO_SAFEGUARDS, False) == observer_rhs(sigma, khat, op)


def _noise_run(params, n=3000, noise=0.02, seed=0):
    """Velocity = white noise (std ``noise``) around zero, no disturbance, 30 Hz: khat at the end."""
    rng = np.random.default_rng(seed)
    obs = AdaptiveObserver(params, 1)
    obs.reset([0.0])
    for _ in range(n):
        obs.update(1 / 30, rng.normal(0.0, noise, 1), [0.0])
    return float(obs.khat[0]), obs


def test_noise_alone_grows_khat_with_the_papers_observer_and_not_with_a_dead_zone():
    """GIVEN 0.02 m/s velocity noise and no disturbance (PX4 SIH's estimate, at rest)
    WHEN the paper's observer (eps_o 0.005) runs 100 s THEN khat grows well above zero;
    WITH eps_o 0.05, dead zone 0.04 m/s and mu 0.05 THEN khat stays below 0.05 m/s^2."""
    k_paper, _ = _noise_run(ObserverParams())
    k_safe, _ = _noise_run(ObserverParams(eps_o=0.05, gamma=50.0, mu=0.05, sigma_dead_m_s=0.04))
    assert k_paper > 1.0
    assert k_safe < 0.05


def test_khat_never_exceeds_k_max_and_the_estimate_never_exceeds_its_clip():
    """GIVEN a 20 m/s^2 persistent error (the thrust deficit of a saturated start)
    WHEN k_max = 3 and dhat_max = 4 THEN khat <= 3 and |dhat| <= 4 at every sample."""
    obs = AdaptiveObserver(ObserverParams(k_max=3.0, dhat_max_m_s2=4.0), 1)
    obs.reset([0.0])
    v = 0.0
    for _ in range(300):
        v -= 20.0 / 30
        d = obs.update(1 / 30, [v], [0.0])
        assert obs.khat[0] <= 3.0
        assert abs(d[0]) <= 4.0


def test_khat_is_held_while_saturated_when_conditional_integration_is_on():
    """GIVEN a persistent error WHEN every interval is flagged saturated THEN khat stays at k0;
    WITHOUT the flag it grows (the paper's law ignores saturation)."""
    for freeze, grows in ((True, False), (False, True)):
        obs = AdaptiveObserver(ObserverParams(freeze_when_saturated=freeze), 1)
        obs.reset([0.0])
        for i in range(60):
            obs.update(1 / 30, [-20.0 * i / 30], [0.0], saturated=True)
        assert bool(obs.khat[0] > 0.1) is grows


def test_k0_above_k_max_is_refused_naming_the_field():
    with pytest.raises(ValueError, match="k0"):
        ObserverParams(k0=5.0, k_max=3.0)


def test_thrust_lag_without_lag_is_the_command_and_with_lag_is_the_exact_exponential():
    """GIVEN a step of the command from 10 N to 20 N at t = 0
    WHEN tau = 0 THEN the mean applied thrust over any interval is 20 N;
    WHEN tau = 0.05 s THEN at 0.1 s it is 20 - 10 e^-2 and the 0..0.1 s mean is
    20 - 10 (0.05/0.1)(1 - e^-2) (the first-order solution)."""
    lag0 = ThrustLag(0.0, 0.0, 10.0)
    lag0.push(0.0, 20.0)
    assert lag0.advance(0.1) == pytest.approx(20.0)
    lag = ThrustLag(0.05, 0.0, 10.0)
    lag.push(0.0, 20.0)
    mean = lag.advance(0.1)
    assert lag.applied_n == pytest.approx(20.0 - 10.0 * math.exp(-2.0), rel=1e-12)
    assert mean == pytest.approx(20.0 - 10.0 * 0.5 * (1.0 - math.exp(-2.0)), rel=1e-12)


def test_thrust_lag_applies_a_command_only_from_its_effective_time():
    """GIVEN a command that acts from t = 0.05 s (transport delay) WHEN advancing 0..0.1 s
    with no lag THEN the mean is half the old and half the new thrust."""
    lag = ThrustLag(0.0, 0.0, 10.0)
    lag.push(0.05, 20.0)
    assert lag.advance(0.1) == pytest.approx(15.0)


def test_thrust_lag_predict_does_not_change_the_state():
    lag = ThrustLag(0.05, 0.0, 10.0)
    lag.push(0.0, 20.0)
    end, mean = lag.predict(0.1)
    assert lag.t_s == 0.0 and lag.applied_n == 10.0
    assert end == pytest.approx(20.0 - 10.0 * math.exp(-2.0))


_TICK = st.tuples(st.floats(0.0, 0.05), st.floats(0.0, 0.05),
                  st.tuples(*[st.floats(-1.0, 1.0)] * 3), st.tuples(*[st.floats(-1.0, 1.0)] * 3))


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 0.5), st.lists(_TICK, min_size=1, max_size=12))
def test_the_axis_lag_is_a_thrust_lag_per_component_to_the_bit(tau, ticks):
    """GIVEN any attitude lag and ticks (time step, horizon, measured axis, commanded axis; a
    zero step repeats the time, a command may replace a pending one) WHEN the axis lag starts
    each tick from the measured axis and averages over the horizon THEN each component is what
    a ThrustLag of that component's commands gives (advanced to the tick, set to the measured
    value, predicted over the horizon), bit for bit: the same algebra, shared over the axes."""
    axis = AxisLag(tau, 0.0, (0.0, 0.0, 1.0))
    lags = [ThrustLag(tau, 0.0, v) for v in (0.0, 0.0, 1.0)]
    t = 0.0
    for dt, horizon, measured, commanded in ticks:
        t += dt
        got = axis.mean_from(t, measured, t + horizon)
        want = []
        for lag, v in zip(lags, measured, strict=True):
            lag.advance(t)
            lag.applied_n = v
            want.append(lag.predict(t + horizon)[1])
        assert got == tuple(want)
        axis.push(t + horizon, commanded)
        for lag, v in zip(lags, commanded, strict=True):
            lag.push(t + horizon, v)


def test_rate_limits_move_at_most_rate_times_dt_exactly():
    assert rate_limit(1.0, 3.0, 10.0, 0.1) == (2.0, True)
    assert rate_limit(1.0, 1.5, 10.0, 0.1) == (1.5, False)
    assert rate_limit(1.0, -3.0, 10.0, 0.1) == (0.0, True)
    z0 = np.array([0.0, 0.0, 1.0])
    zt = np.array([math.sin(0.5), 0.0, math.cos(0.5)])
    z, lim = limit_tilt_rate(z0, zt, 2.0, 0.1)
    assert lim and math.acos(z[2]) == pytest.approx(0.2, abs=1e-12)


def test_velocity_filter_raw_is_identity_and_filtered_lowpasses_noise():
    rng = np.random.default_rng(1)
    f_raw, f_lp = VelocityFilter("raw"), VelocityFilter("filtered", cutoff_hz=2.0)
    out = []
    for k in range(600):
        v = rng.normal(0.0, 0.02, 3)
        assert np.array_equal(f_raw.update(k / 30, np.zeros(3), v), v)
        out.append(f_lp.update(k / 30, np.zeros(3), v))
    assert np.std(out[30:]) < 0.5 * 0.02
    with pytest.raises(ValueError, match="velocity mode"):
        VelocityFilter("kalman")


def test_fused_velocity_removes_a_bias_its_position_does_not_show_and_keeps_the_rest():
    """GIVEN a vehicle moving at 0.3 sin(0.5 t) m/s whose reported velocity carries a 0.05 m/s
    bias its reported position does not (as PX4 SIH's EKF2 reports, docs/real-sitl), sampled at
    30 Hz with 2 mm position and 0.02 m/s velocity noise
    WHEN the loop's velocity is ``fused`` (bias time constant 0.5 s)
    THEN after 5 time constants the bias left is under 0.01 m/s (the position noise enters as
    ~ sigma_p / tau = 4 mm/s, 3 sigma of it = 0.012 m/s over the mean of 3 axes' samples) and the
    output follows the true velocity with no lag of its own: its error is no larger than the raw
    noise plus that residual (no low-pass: the 0.5 rad/s motion is not attenuated)."""
    rng = np.random.default_rng(3)
    f = VelocityFilter("fused", fuse_tau_s=0.5)
    bias = np.array([0.05, -0.05, 0.03])
    p_true = np.zeros(3)
    errs, dt = [], 1.0 / 30.0
    for k in range(900):
        t = k * dt
        v_true = 0.3 * np.sin(0.5 * t) * np.ones(3)
        p_true = p_true + v_true * dt
        out = f.update(t, p_true + rng.normal(0.0, 0.002, 3), v_true + bias + rng.normal(0.0, 0.02, 3))
        if t > 2.5:
            errs.append(out - v_true)
    errs = np.array(errs)
    assert np.all(np.abs(errs.mean(axis=0)) < 0.01), errs.mean(axis=0)
    assert np.sqrt(np.mean(errs ** 2)) < 0.02 + 0.01
    assert np.allclose(f.bias_m_s, bias, atol=0.02)
    # a repeated sample (same vehicle time) changes nothing and returns the last output
    last = f.update(t, p_true, v_true)
    assert np.array_equal(last, out)


def test_fused_velocity_on_a_consistent_estimate_is_the_estimate_within_half_a_sample():
    """GIVEN an estimate whose velocity is its position's rate (no bias), accelerating at
    0.5 m/s^2 WHEN fused THEN the output differs from the raw velocity only by the half-sample
    offset of a finite difference, a * dt / 2 = 8.3 mm/s at 30 Hz (the filter is transparent)."""
    f = VelocityFilter("fused", fuse_tau_s=0.5)
    dt = 1.0 / 30.0
    for k in range(300):
        t = k * dt
        out = f.update(t, np.full(3, 0.25 * t * t), np.full(3, 0.5 * t))
        if k > 100:
            assert np.all(np.abs(out - 0.5 * t) <= 0.5 * dt / 2 + 1e-9)


def test_velocity_filter_refuses_non_positive_time_constants():
    with pytest.raises(ValueError, match="fuse_tau_s must be positive"):
        VelocityFilter("fused", fuse_tau_s=0.0)
    # the default bias time constant, exactly (the loop option and the filter agree)
    assert LoopOptions().velocity_fuse_tau_s == 0.3 and VelocityFilter("fused").fuse_tau_s == 0.3


def test_feedforward_lead_is_the_estimate_one_lag_ahead_at_low_frequency():
    """GIVEN an estimate d(t) = 0.5 sin t (case 1's horizontal disturbance) sampled at 30 Hz and
    a lead of 0.225 s (PX4 SIH's attitude loop + motors) with its derivative low-passed over
    0.225 s WHEN led THEN after the filter settles it is d(t + 0.225 s) within 0.04 m/s^2, a
    third of the unled estimate's 0.112 m/s^2 (the lead (1 + 0.45 s) / (1 + 0.225 s) against
    exp(0.225 s) at 1 rad/s: |1.048 + 0.214j - (0.975 + 0.223j)| x 0.5 = 0.037; measured 0.037)."""
    lead = DisturbanceLead((0.225, 0.225, 0.05), 0.225)
    dt, worst, worst_unled = 1.0 / 30.0, 0.0, 0.0
    for k in range(600):
        t = k * dt
        d = np.array([0.5 * math.sin(t), 0.5 * math.cos(t), 0.0])
        out = lead.update(t, d)
        if t > 3.0:
            ahead = np.array([0.5 * math.sin(t + 0.225), 0.5 * math.cos(t + 0.225), 0.0])
            worst = max(worst, float(np.max(np.abs(out - ahead))))
            worst_unled = max(worst_unled, float(np.max(np.abs(d - ahead))))
    assert worst < 0.04 and worst_unled > 0.11


def test_feedforward_lead_amplifies_white_noise_less_than_a_single_filter_stage_would():
    """GIVEN a constant estimate with 0.05 m/s^2 white noise at 30 Hz WHEN led over tau =
    0.225 s horizontally, 0.05 s vertically with tau_f = 0.225 s THEN the output noise is at
    most 1.6 and 1.15 times the input's (measured 1.46-1.50 and 1.11: the lead's gain peaks at
    1 + tau / tau_f near 2 / tau_f and falls back towards 1 above, so the band's mean square
    stays under the peak; one first-order stage of tau_f, which holds the peak gain up to the
    sample rate, gave 1.93-1.97 and 1.22 on the same samples), and the mean is unchanged."""
    rng = np.random.default_rng(5)
    lead = DisturbanceLead((0.225, 0.225, 0.05), 0.225)
    out = np.array([lead.update(k / 30.0, 0.3 + rng.normal(0.0, 0.05, 3)) for k in range(3000)])[30:]
    std = out.std(axis=0)
    assert np.all(std[:2] <= 1.6 * 0.05) and std[2] <= 1.15 * 0.05
    assert np.allclose(out.mean(axis=0), 0.3, atol=0.01)
    with pytest.raises(ValueError, match="filter_s must be positive"):
        DisturbanceLead((0.1, 0.1, 0.1), 0.0)


def test_the_smoothed_lead_passes_less_white_noise_and_still_leads_a_slow_disturbance():
    """GIVEN the same lead (0.225 s horizontally, 0.05 s vertically, tau_f 0.225 s) with the
    estimate's own path low-passed over 0.056 s horizontally (the loop's 0.25 x tau_f) and not
    vertically WHEN led
    THEN on 0.05 m/s^2 of white noise at 30 Hz the horizontal output noise is at most 1.3 times
    the input's (measured 1.16-1.21; unsmoothed 1.46-1.50 on the same samples, the estimate's
    own path passing unfiltered), the vertical one equal to the unsmoothed lead's to the bit, the
    mean unchanged; and case 1's 0.5 sin t is still led to d(t + 0.225 s) within 0.045 m/s^2
    (measured 0.040; the smoothing's delay is made up by the derivative path's longer lead,
    1 / (1 + ts s) + (tau + ts) s / (1 + tau_f s / 2)^2 against exp(tau s) at 1 rad/s:
    0.5 |1.059 + 0.215j - (0.975 + 0.223j)| = 0.042), against 0.112 unled."""
    ts = 0.25 * 0.225
    rng = np.random.default_rng(5)
    noise = 0.3 + rng.normal(0.0, 0.05, (3000, 3))
    outs = []
    for smooth in ((ts, ts, 0.0), 0.0):
        lead = DisturbanceLead((0.225, 0.225, 0.05), 0.225, smooth_s=smooth)
        outs.append(np.array([lead.update(k / 30.0, noise[k]) for k in range(3000)])[30:])
    smoothed, plain = outs
    assert np.all(smoothed.std(axis=0)[:2] <= 1.3 * 0.05)
    assert np.all(plain.std(axis=0)[:2] >= 1.4 * 0.05)
    np.testing.assert_array_equal(smoothed[:, 2], plain[:, 2])
    assert np.allclose(smoothed.mean(axis=0), 0.3, atol=0.01)
    lead = DisturbanceLead((0.225, 0.225, 0.05), 0.225, smooth_s=(ts, ts, 0.0))
    worst = 0.0
    for k in range(600):
        t = k / 30.0
        out = lead.update(t, np.array([0.5 * math.sin(t), 0.5 * math.cos(t), 0.0]))
        if t > 3.0:
            ahead = np.array([0.5 * math.sin(t + 0.225), 0.5 * math.cos(t + 0.225), 0.0])
            worst = max(worst, float(np.max(np.abs(out - ahead))))
    assert worst < 0.045
    with pytest.raises(ValueError, match="smooth_s must be >= 0"):
        DisturbanceLead((0.1, 0.1, 0.1), 0.1, smooth_s=(-0.01, 0.0, 0.0))


def test_the_loops_lead_smooths_the_horizontal_estimate_over_a_quarter_of_the_inner_lag():
    """GIVEN the feed-forward lead on, attitude_tau 0.175 s and thrust lag 0.05 s THEN the
    controller's lead smooths the horizontal estimate over exactly 0.25 x 0.225 s and the
    vertical one not at all (the vertical axis moves the thrust, not the tilt)."""
    from offboard_fxt.control.robust import LEAD_SMOOTH_FRACTION

    assert LEAD_SMOOTH_FRACTION == 0.25
    loop = LoopOptions(thrust_lag_s=0.05, attitude_tau_s=0.175, feedforward_lead=True)
    lead = FxtPositionController(mass_kg=1.0, g_m_s2=9.81, loop=loop)._lead
    np.testing.assert_allclose(lead.smooth_s, [0.25 * 0.225, 0.25 * 0.225, 0.0], rtol=0, atol=1e-15)


def test_the_feedforward_lead_leads_the_reference_acceleration_by_its_jerk():
    """GIVEN a vehicle exactly on a reference (no error, no observer) whose acceleration is
    (0.2, -0.1, 0) m/s^2 and jerk (0.5, 0.3, 0.2) m/s^3, and a loop with attitude_tau 0.175 s and
    thrust lag 0.05 s WHEN one step is computed with and without ``feedforward_lead`` THEN the
    commanded acceleration differs by exactly tau x jerk per axis (0.225 s horizontally, 0.05 s
    vertically): the feed-forward acts where the vehicle will be when it has followed it."""
    state = VehicleState(t_s=1.0, pos_enu_m=np.array([0.0, 0.0, 1.0]), vel_enu_m_s=np.zeros(3),
                         q_wxyz=np.array([1.0, 0.0, 0.0, 0.0]), omega_flu_rad_s=np.zeros(3))
    ref = Reference(t_s=1.0, pos_enu_m=np.array([0.0, 0.0, 1.0]), acc_enu_m_s2=np.array([0.2, -0.1, 0.0]),
                    jerk_enu_m_s3=np.array([0.5, 0.3, 0.2]))
    u = {}
    for lead in (False, True):
        loop = LoopOptions(thrust_lag_s=0.05, attitude_tau_s=0.175, feedforward_lead=lead)
        ctrl = FxtPositionController(mass_kg=1.0, g_m_s2=9.81, loop=loop)
        ctrl.reset(state, ref)
        u[lead] = np.asarray(ctrl.update(1.0, state, ref).accel_cmd_enu_m_s2)
    assert np.allclose(u[True] - u[False], np.array([0.225, 0.225, 0.05]) * [0.5, 0.3, 0.2], atol=1e-12)


def test_the_lead_is_off_by_default_and_the_papers_loop_unchanged():
    """GIVEN the default loop options WHEN a controller is built THEN no lead exists (the paper
    study does not move) and ``feedforward_lead`` alone makes the options non-ideal."""
    assert LoopOptions().feedforward_lead is False and LoopOptions().ideal
    assert not LoopOptions(feedforward_lead=True).ideal
    ctrl = FxtPositionController(mass_kg=1.0, g_m_s2=9.81)
    assert ctrl._lead is None


def _ctrl(loop=None, observer=None):
    from offboard_fxt.control.factory import make_observer

    return FxtPositionController(mass_kg=2.0, g_m_s2=9.81, observer=make_observer(observer),
                                 loop=loop)


def test_the_default_loop_options_are_the_papers_loop_output_for_output():
    """GIVEN the same inputs WHEN one controller has no loop options and one has
    LoopOptions() THEN every command is identical (the default adds nothing)."""
    a, b = _ctrl(None), _ctrl(LoopOptions())
    assert LoopOptions().ideal
    for k in range(30):
        st_ = VehicleState(t_s=k / 30, pos_enu_m=(0.1 * k, 0, 1), vel_enu_m_s=(0.1, 0, 0.01 * k))
        ref = Reference(t_s=k / 30, pos_enu_m=(0.1 * k + 0.05, 0, 1.2))
        ca, cb = a.update(k / 30, st_, ref), b.update(k / 30, st_, ref)
        assert ca.thrust_n == cb.thrust_n and np.array_equal(ca.q_wxyz, cb.q_wxyz)


def test_thrust_rate_limit_holds_in_the_controller_at_its_exact_value():
    """GIVEN thrust_rate_max = 2 hover/s at 30 Hz WHEN the reference jumps 1 m up THEN the
    thrust moves at most 2 m g / 30 per tick."""
    c = _ctrl(make_loop_options({"thrust_rate_max": 2.0}))
    prev = None
    for k in range(10):
        st_ = VehicleState(t_s=k / 30, pos_enu_m=(0, 0, 1), vel_enu_m_s=(0, 0, 0))
        cmd = c.update(k / 30, st_, Reference(t_s=k / 30, pos_enu_m=(0, 0, 2.0)))
        if prev is not None:
            assert abs(cmd.thrust_n - prev) <= 2.0 * 2.0 * 9.81 / 30 + 1e-9
        prev = cmd.thrust_n


def test_flight_gains_satisfy_their_own_local_gain_rule_and_report_the_bound():
    """GIVEN the airframe family's lags WHEN flight_gains gives gains THEN the local-gain check
    passes, the placed pole times tau_eff is ALPHA, and the Theorem-6 bound is finite."""
    for lag, att in ((0.019, 0.16), (0.05, 0.19), (0.08, 0.17), (0.1, 0.3)):
        fg = flight_gains(lag, att, velocity_noise_m_s=0.02)
        chk = check_local_gain(fg.gains, lag, att)
        assert chk.ok
        assert chk.surface_slope == pytest.approx(fg.omega_rad_s)
        assert chk.reaching_slope == pytest.approx(fg.omega_rad_s)
        assert math.isfinite(fg.theorem6_bound_s) and fg.theorem6_bound_s > 2.0
        assert fg.observer.eps_o >= 2.5 * 0.02


def test_the_papers_gains_break_the_rule_on_a_lagged_vehicle():
    """GIVEN the paper's position gains (local gain 7.7 1/s) on PX4 SIH's quadx (50 ms motors,
    ~0.19 s attitude) THEN the check fails with a message naming the limit."""
    from offboard_fxt.control.config import FxtGains

    chk = check_local_gain(FxtGains(), 0.05, 0.19)
    assert not chk.ok and chk.limit == pytest.approx(ALPHA_MAX / 0.24)
    assert "limit cycle" in chk.message


def test_before_lift_off_the_step_sends_the_ground_ramp_and_the_observer_does_not_integrate():
    """GIVEN a control step with the lift-off gate (2 s ramp, 0.5 -> 1.3 hover) WHEN the vehicle
    sits on the ground for 1 s with the reference 1 m above THEN the thrust sent is exactly the
    ramp (0.9 m g at 1 s), level, the reference time holds at 0 and khat stays 0 (the ground
    reaction is not a disturbance); WHEN it lifts off THEN the controller's command is sent."""
    from offboard_fxt.control.factory import make_observer
    from offboard_fxt.control.step import ControlStep, LiftOffGate, StepConfig, tilt_of

    obs = ObserverParams(eps_o=0.05, k_max=3.0, freeze_when_saturated=True)
    ctrl = FxtPositionController(mass_kg=1.0, g_m_s2=9.81, observer=make_observer(obs),
                                 loop=make_loop_options({"predict": True}))
    step = ControlStep(ctrl, None, StepConfig(liftoff=LiftOffGate(thrust_ramp_s=2.0)))
    st0 = VehicleState(t_s=0.0, pos_enu_m=(0, 0, 0), vel_enu_m_s=(0, 0, 0))
    step.reset(st0, Reference(t_s=0.0, pos_enu_m=(0, 0, 1.0)), lifted_off=False)
    for k in range(1, 31):
        t = k / 30
        st_ = VehicleState(t_s=t, pos_enu_m=(0, 0, 0), vel_enu_m_s=(0, 0, 0))
        assert step.reference_time_s(t, False) == 0.0
        out = step.update(st_, Reference(t_s=t, pos_enu_m=(0, 0, 1.0)), delay_s=0.02, lifted_off=False)
        assert out.thrust_n == pytest.approx(9.81 * (0.5 + 0.8 * t / 2.0), rel=1e-12)
        assert tilt_of(out.q_wxyz) == pytest.approx(0.0, abs=1e-12)
        assert np.all(ctrl.observer.khat == 0.0)
    out = step.update(VehicleState(t_s=1.1, pos_enu_m=(0, 0, 0.06), vel_enu_m_s=(0, 0, 0.3)),
                      Reference(t_s=1.1, pos_enu_m=(0, 0, 0.0)), delay_s=0.02, lifted_off=True)
    assert out.thrust_n == out.thrust_cmd_n and step.lifted_off
