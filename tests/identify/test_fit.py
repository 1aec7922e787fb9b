"""The identification fits recover known parameters from synthetic, noisy telemetry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from offboard_fxt.identify.fit import (
    NotEnoughExcitation,
    applied_times,
    fine_grid,
    first_order,
    fit_attitude,
    fit_echo_delay,
    fit_link_delay,
    fit_thrust_accel,
    fit_vertical,
    hold,
)
from tests.identify.synth import accel, attitude, echo, vertical


def test_first_order_step_matches_the_closed_form():
    """GIVEN a unit step through a 50 ms lag on the 1 ms grid
    WHEN it is filtered
    THEN it equals 1 - exp(-t/tau) at the grid points (exact discretisation, 1e-12)."""
    t = fine_grid(0.0, 0.5)
    u = np.where(t > 0.0, 1.0, 0.0)
    u[0] = 0.0
    y = first_order(u, 0.05)
    expect = 1.0 - np.exp(-(t - t[1]) / 0.05)
    assert np.allclose(y[1:], np.clip(expect[1:], 0, None), atol=1e-12)


def test_hold_keeps_each_command_until_the_next():
    """GIVEN commands at 0, 1, 2 s WHEN held THEN the value at 1.5 s is the second one."""
    assert hold(np.array([0.0, 1.0, 2.0]), np.array([5.0, 6.0, 7.0]), np.array([-1.0, 1.5, 9.0])).tolist() == [5, 6, 7]


@pytest.mark.parametrize(("tau", "theta"), [(0.05, 0.03), (0.1, 0.05), (0.02, 0.06)])
def test_vertical_fit_recovers_lag_dead_time_and_hover(tau, theta):
    """GIVEN 15 s of +-0.05 thrust steps (0.3 s period) through a known lag, dead time and drag,
    velocity at 30 Hz with 0.02 m/s white noise (PX4 SIH's measured estimate noise)
    WHEN the vertical response is fitted
    THEN hover is within 0.005 (issue target 0.02), the lag within 20 % or 3 ms (one 30 Hz
    sample spans 33 ms: a 10-20 ms lag is resolved to a few ms, not to 20 %), the dead time
    within 10 ms, and the truth lies inside 4 sigma of the reported uncertainty."""
    t, vz, tc, u = vertical(tau=tau, theta=theta, hover=0.49, noise=0.02, amp=0.05, period=0.3,
                            duration=15, seed=3)
    f = fit_vertical(t, vz, tc, u)
    assert abs(f["hover_thrust"].value - 0.49) < 0.005
    assert abs(f["lag_s"].value - tau) < max(0.2 * tau, 0.003)
    assert abs(f["dead_time_s"].value - theta) < 0.010
    assert abs(f["lag_s"].value - tau) < 4 * f["lag_s"].std
    assert abs(f["gain_m_s2"].value - 9.81 / 0.49) < 4 * f["gain_m_s2"].std
    assert abs(f["drag_1_s"].value - 0.3) < 0.1


def test_vertical_fit_says_when_thrust_was_not_excited():
    """GIVEN a hover with the thrust command nearly constant (std 0.001)
    WHEN the vertical response is fitted THEN it refuses with a message naming the cause."""
    t, vz, tc, u = vertical(amp=0.0, noise=0.01, duration=10)
    u = 0.5 + 0.001 * np.sin(tc)
    with pytest.raises(NotEnoughExcitation, match="no thrust excitation"):
        fit_vertical(t, vz, tc, u)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tau=st.floats(0.03, 0.3), theta=st.floats(0.0, 0.08), seed=st.integers(0, 1000))
def test_attitude_fit_recovers_any_first_order_response(tau, theta, seed):
    """GIVEN any first-order attitude loop (tau 30-300 ms, dead time 0-80 ms), +-3.4 deg steps,
    angle at 100 Hz with 0.1 deg noise
    WHEN fitted THEN tau is within 10 % and the dead time within 5 ms."""
    t, a, tc, uc = attitude(tau=tau, theta=theta, noise_rad=math.radians(0.1), seed=seed, duration=12)
    f = fit_attitude(t, a, tc, uc)
    assert abs(f["tau_s"].value - tau) < 0.1 * tau
    assert abs(f["dead_time_s"].value - theta) < 0.005
    assert abs(f["bandwidth_hz"].value - 1 / (2 * math.pi * tau)) < 0.1 / (2 * math.pi * tau) * 1.2


def test_attitude_fit_at_telemetry_rate_with_gain_below_one():
    """GIVEN an attitude loop that reaches only 90 % of the command, sampled at 30 Hz
    WHEN fitted THEN the gain is 0.9 +- 0.02 and tau within 10 %."""
    t, a, tc, uc = attitude(tau=0.15, theta=0.03, gain=0.9, rate_hz=30.0, seed=5)
    f = fit_attitude(t, a, tc, uc, axis="pitch")
    assert abs(f["gain"].value - 0.9) < 0.02
    assert abs(f["tau_s"].value - 0.15) < 0.015


def test_attitude_fit_says_when_the_axis_was_not_excited():
    """GIVEN a command that stays within 0.1 deg WHEN fitted THEN NotEnoughExcitation."""
    t, a, tc, uc = attitude(amp_rad=0.0, duration=8)
    with pytest.raises(NotEnoughExcitation, match="no roll excitation"):
        fit_attitude(t, a, tc, uc * 0.1, axis="roll")


@given(latency=st.floats(0.0, 0.05), speed=st.sampled_from([1.0, 2.0, 4.0]), seed=st.integers(0, 99))
@settings(max_examples=25, deadline=None)
def test_link_delay_is_half_the_median_round_trip_in_vehicle_time(latency, speed, seed):
    """GIVEN round trips of 2 x latency + 0.4 ms jitter, measured on the wall clock of a plant at
    ``speed``
    WHEN the link delay is fitted THEN it is the one-way latency in vehicle time within 0.5 ms."""
    rng = np.random.default_rng(seed)
    rtt_wall = (2 * latency + rng.uniform(0, 0.0004, 60)) / speed
    d = fit_link_delay(rtt_wall, speed)
    assert abs(d.value - latency) < 0.0005


def test_link_delay_without_round_trips_is_nan():
    """GIVEN no TIMESYNC answers WHEN fitted THEN NaN (not a made-up zero)."""
    assert math.isnan(fit_link_delay([], 1.0).value)


@pytest.mark.parametrize("delay", [0.0, 0.013, 0.047])
def test_echo_delay_recovers_the_transport_delay(delay):
    """GIVEN setpoints changing every 33 ms and an echo sampled every 100 ms at random phase,
    showing the setpoint sent ``delay`` earlier
    WHEN fitted THEN the delay is recovered within 2 ms."""
    rng = np.random.default_rng(1)
    ts = np.arange(0.0, 20.0, 1 / 30)
    vs = 0.5 + rng.normal(0, 0.03, ts.size)
    te = np.sort(rng.uniform(1.0, 19.5, 200))
    ve = hold(ts, vs, te - delay)
    d = fit_echo_delay(ts, vs, te, ve)
    assert abs(d.value - delay) < 0.002


@given(sigma=st.floats(0.001, 0.05), seed=st.integers(0, 999))
@settings(max_examples=20, deadline=None)
def test_velocity_noise_recovers_white_noise_on_a_smooth_signal(sigma, seed):
    """GIVEN 30 Hz samples of a slow manoeuvre (0.3 m/s at 0.2 Hz) plus white noise of std sigma
    WHEN the noise is measured THEN it is sigma within 15 % (600 samples: the std's own standard
    error is 3 %; the quadratic fit's bias on the manoeuvre is below 1e-4 m/s)."""
    from offboard_fxt.identify.fit import velocity_noise

    rng = np.random.default_rng(seed)
    t = np.arange(0, 20, 1 / 30)
    v = 0.3 * np.sin(2 * np.pi * 0.2 * t) + rng.normal(0, sigma, t.size)
    assert abs(velocity_noise(t, v).value - sigma) < 0.15 * sigma


def test_applied_times_place_each_command_at_its_onset_from_a_fast_echo():
    """GIVEN 30 Hz commands received 20 ms plus an exponential jitter (mean 30 ms: the bundled
    plant's transport at x2 on a loaded machine had 5-95 % of 0-45 ms) after their state, echoed
    at 250 Hz
    WHEN the onsets are recovered from the echo
    THEN most commands show (a jitter this large supersedes some within one echo period: 73 %
    show here, 99.7-100 % in the plant's flights), each that showed is placed within half an
    echo period (2 ms, plus float rounding) of its true receipt, and none (shown or not) is
    placed before it was sent or before the command sent ahead of it."""
    rng = np.random.default_rng(4)
    ts = np.arange(0.0, 10.0, 1 / 30)
    u = 0.5 + rng.normal(0, 0.02, ts.size)
    rx, te, ve = echo(ts, u, seed=4)
    on, seen = applied_times(ts, u, te, ve)
    assert seen.mean() >= 0.65
    assert np.all(np.abs(on[seen] - rx[seen]) <= 0.5 / 250 + 1e-9)
    assert np.all(on >= ts) and np.all(np.diff(on) >= 0)


@pytest.mark.parametrize("tau", [0.01, 0.05])
def test_accelerometer_fit_recovers_the_lag_under_imu_noise(tau):
    """GIVEN 15 s of +-0.08 thrust steps (0.3 s period) through a known lag, an accelerometer at
    250 Hz with PX4 SIH's 1.4 m/s^2 of white noise, the commands at their onsets
    WHEN the thrust lag is fitted on the specific force
    THEN it is within 20 % of the truth (the issue's target) and within 4 sigma of its reported
    uncertainty, and the dead time within 5 ms of zero. (Over 20 noise draws at 50 ms: mean
    50.4 ms, spread 3.6 ms, the reported sigma 3.6-4.1 ms; at 100 ms the spread is 15 %, which is
    why the velocity's lag is weighed in there.)"""
    t, f, tc, u = accel(tau=tau, hover=0.49, seed=2)
    r = fit_thrust_accel(t, f, tc, u, min_dead_time_s=-0.005)
    assert abs(r["lag_s"].value - tau) < 0.2 * tau
    assert abs(r["lag_s"].value - tau) < 4 * r["lag_s"].std
    assert abs(r["dead_time_s"].value) < 0.005
    assert abs(r["gain_m_s2"].value - 9.81 / 0.49) < 4 * r["gain_m_s2"].std


def test_accelerometer_fit_says_when_thrust_was_not_excited():
    """GIVEN a constant thrust command WHEN the accelerometer fit runs THEN it raises
    NotEnoughExcitation naming the thrust."""
    t, f, tc, u = accel(amp=0.0)
    with pytest.raises(NotEnoughExcitation, match="thrust"):
        fit_thrust_accel(t, f, tc, np.full(u.size, 0.5))


def test_vertical_fit_with_the_lag_held_finds_the_dead_time():
    """GIVEN the vertical model with a 10 ms lag behind a 16 ms dead time (PX4 SIH's estimate
    delay), velocity at 30 Hz with 0.02 m/s noise: a lag the velocity cannot separate from the
    dead time by itself
    WHEN it is fitted with the lag held at its true value
    THEN the dead time is found within 3 ms, the lag is returned as held with no variance."""
    t, vz, tc, u = vertical(tau=0.01, theta=0.016, hover=0.49, noise=0.02, amp=0.08, period=0.3,
                            duration=15, seed=5)
    f = fit_vertical(t, vz, tc, u, lag_s=0.01)
    assert f["lag_s"].value == 0.01 and f["lag_s"].std == 0.0
    assert abs(f["dead_time_s"].value - 0.016) < 0.003
    with pytest.raises(ValueError, match="not both"):
        fit_vertical(t, vz, tc, u, lag_s=0.01, dead_time_s=0.016)
