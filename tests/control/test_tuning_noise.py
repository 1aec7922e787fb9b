"""The gain rule and the estimate's noise: the outer pole and the velocity path it derives."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.control import tuning as T
from offboard_fxt.control.tuning import flight_gains, hold_activity_deg, velocity_path


def test_the_rules_limits_are_the_stated_values():
    # GIVEN the rule's configuration THEN each limit is its documented value
    assert T.TILT_ACTIVITY_MAX_DEG == 3.0
    assert T.ALPHA_MIN == 0.25
    assert T.ALPHA == 0.55 and T.ALPHA_MAX == 0.6
    assert T.FUSE_TAU_S == 0.3
    assert (T.ACTIVITY_BASE, T.ACTIVITY_SLOPE) == (25.3, 353.0)


def test_without_noise_or_without_a_budget_the_pole_is_where_the_lags_put_it():
    # GIVEN a vehicle whose estimate has no noise, or noise and no activity budget (the default)
    # WHEN the rule places the pole THEN it is ALPHA / tau_eff, exactly as before the rule took
    # the noise (the predicted activity is still reported)
    for noise, pos, cap in ((0.0, 0.0, T.TILT_ACTIVITY_MAX_DEG), (0.03, 0.0, None), (0.023, 0.0031, None)):
        fg = flight_gains(0.05, 0.175, velocity_noise_m_s=noise, position_noise_m=pos,
                          tilt_activity_max_deg=cap)
        assert fg.alpha == T.ALPHA and fg.omega_rad_s == pytest.approx(0.55 / 0.225, rel=1e-12)
    assert math.isinf(flight_gains(0.05, 0.175).alpha_noise)
    sih = flight_gains(0.05, 0.175, velocity_noise_m_s=0.023, position_noise_m=0.0031)
    assert sih == flight_gains(0.05, 0.175, velocity_noise_m_s=0.023, position_noise_m=0.0031,
                               tilt_activity_max_deg=None)
    assert sih.activity_deg == pytest.approx(hold_activity_deg(T.ALPHA, sih.velocity.noise_m_s))


def test_a_velocity_noise_its_position_does_not_share_leaves_the_pole():
    # GIVEN 0.02 m/s of velocity noise and no position noise (white velocity noise: nothing moves
    # like the vehicle; the bundled x500 file) THEN the pole stays at ALPHA; GIVEN the position
    # noise an inertial estimator's random walk leaves (0.078 s x the velocity figure) THEN the
    # whole velocity noise counts
    assert flight_gains(0.019, 0.16, velocity_noise_m_s=0.02, tilt_activity_max_deg=3.0).alpha == T.ALPHA
    assert T.RANDOM_WALK_RATIO_S == 0.078
    half = velocity_path(0.02, 0.5 * 0.078 * 0.02)
    assert half.noise_m_s == pytest.approx(math.hypot(0.01, 0.5 * 0.078 * 0.02 / 0.3), rel=1e-12)
    full = velocity_path(0.02, 0.078 * 0.02)
    assert full.noise_m_s == pytest.approx(math.hypot(0.02, 0.078 * 0.02 / 0.3), rel=1e-12)


def test_px4_sih_noise_holds_the_pole_at_the_activity_budget():
    # GIVEN the bundled sih_quadx_ekf2 vehicle's figures (0.023 m/s, 0.0031 m: EKF2 against
    # SIH's truth) and a 3 deg budget WHEN the rule places the pole THEN the velocity is fused (0.0031 <= 0.3 * 0.023),
    # its effective noise sqrt(0.023^2 + (0.0031 / 0.3)^2) and alpha the budget's solution
    fg = flight_gains(0.05, 0.175, velocity_noise_m_s=0.023, position_noise_m=0.0031,
                      tilt_activity_max_deg=T.TILT_ACTIVITY_MAX_DEG)
    eff = math.hypot(0.023, 0.0031 / 0.3)
    assert fg.velocity.velocity == "fused" and fg.velocity.fuse_tau_s == 0.3
    assert fg.velocity.noise_m_s == pytest.approx(eff, rel=1e-12)
    assert fg.alpha == pytest.approx((3.0 / eff - 25.3) / 353.0, rel=1e-12)
    assert fg.activity_deg == pytest.approx(3.0, rel=1e-12)
    assert fg.omega_rad_s == pytest.approx(fg.alpha / 0.225, rel=1e-12)
    assert 0.26 < fg.alpha < 0.27


def test_a_noise_beyond_the_budget_stops_at_the_lowest_pole_and_says_so():
    # GIVEN about twice PX4 SIH's noise THEN alpha is ALPHA_MIN and the predicted activity
    # exceeds the budget (what mission check reports)
    fg = flight_gains(0.05, 0.175, velocity_noise_m_s=0.06, position_noise_m=0.006,
                      tilt_activity_max_deg=3.0)
    assert fg.alpha == T.ALPHA_MIN and fg.activity_deg > 3.0
    assert fg.activity_deg == pytest.approx(hold_activity_deg(T.ALPHA_MIN, fg.velocity.noise_m_s))


def test_the_velocity_path_fuses_only_while_the_position_noise_does_not_dominate():
    # GIVEN position noise up to 0.3 s times the velocity noise THEN fused, beyond it raw (the
    # paper model with 0.01 m / 0.02 m/s of white noise: raw 1.8 deg against fused 4.0)
    assert velocity_path(0.02, 0.006).velocity == "fused"
    assert velocity_path(0.02, 0.00601).velocity == "raw"
    assert velocity_path(0.02, 0.01) == T.VelocityPath("raw", 0.3, 0.02)  # 0.01 / 0.078 > 0.02
    assert velocity_path(0.0, 0.0).velocity == "fused"
    with pytest.raises(ValueError, match="position_noise_m"):
        velocity_path(0.02, -0.1)
    with pytest.raises(ValueError, match="tilt_activity_max_deg"):
        flight_gains(0.05, 0.175, velocity_noise_m_s=0.02, tilt_activity_max_deg=0.0)


@settings(max_examples=80, deadline=None)
@given(st.floats(0.0, 0.2), st.floats(0.0, 0.2), st.floats(0.0, 0.05), st.floats(0.0, 0.02),
       st.floats(0.5, 10.0))
def test_more_noise_never_raises_the_pole_and_the_budget_holds_above_the_floor(lag, att, noise,
                                                                               pos_noise, budget):
    """Property: alpha stays in [ALPHA_MIN, ALPHA], does not rise when the velocity noise grows,
    and whenever it is above ALPHA_MIN the predicted activity is within the budget."""
    att = att + 0.02
    a = flight_gains(lag, att, velocity_noise_m_s=noise, position_noise_m=pos_noise,
                     tilt_activity_max_deg=budget)
    b = flight_gains(lag, att, velocity_noise_m_s=noise * 1.5 + 1e-4, position_noise_m=pos_noise,
                     tilt_activity_max_deg=budget)
    assert T.ALPHA_MIN <= a.alpha <= T.ALPHA
    assert b.alpha <= a.alpha + 1e-12
    if a.alpha > T.ALPHA_MIN:
        assert a.activity_deg <= budget * (1 + 1e-9)
    assert a.omega_rad_s == pytest.approx(a.alpha / a.tau_eff_s, rel=1e-12)
