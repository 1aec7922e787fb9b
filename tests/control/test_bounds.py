"""Convergence-time bounds (Theorems 1, 4, 5, 6) against direct integration of their ODEs."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from offboard_fxt.control import bounds as bd
from offboard_fxt.control import functions as fn
from offboard_fxt.control.config import ObserverParams, default_gains


def _settle(rhs, y0, t_max, level):
    """First time |y| <= level for y' = rhs(y) (event location, tight tolerances)."""
    def ev(t, y):
        return abs(y[0]) - level

    ev.terminal = True
    sol = solve_ivp(lambda t, y: [rhs(y[0])], (0, t_max), [y0], events=ev, rtol=1e-10,
                    atol=1e-12, method="LSODA")
    return sol.t_events[0][0] if sol.t_events[0].size else math.inf


def test_theorem1_settles_from_v0_1e6_before_tp_at_the_predicted_time():
    # GIVEN V' = -(pi/(p Tp)) (V^(1-p/2) + V^(1+p/2)) from V0 = 1e6 with Tp = 2, p = 0.5
    tp, p = 2.0, 0.5

    def rhs(v):
        v = max(v, 0.0)
        return -(math.pi / (p * tp)) * (v ** (1 - p / 2) + v ** (1 + p / 2))

    t = _settle(rhs, 1e6, 3 * tp, 1e-10)
    # THEN it reaches (numerically) zero before Tp, at (2Tp/pi) arctan(V0^(p/2)); the ODE is
    # only approached as V^(3/4) near zero, so "zero" is 1e-10 and costs ~ 0.01 s extra
    predicted = bd.theorem1_settling_time(1e6, tp, p)
    assert t < tp
    assert t == pytest.approx(predicted, abs=0.02)
    assert predicted < tp


def test_theorem4_settles_from_x0_1e3_before_its_bound_and_matches_the_exact_time():
    k1, k2, b = 2.0, 2.0, 0.5
    t = _settle(lambda x: -k1 * fn.vpow(x, b) - k2 * x, 1e3, 10.0, 1e-9)
    bound = bd.theorem4_bound(k1, k2, b)
    assert t < bound
    # Reaching exactly 0 from 1e-9 takes ln(1 + (k2/k1) 1e-9^b)/(b k2) ~ 3e-5 s more.
    assert t == pytest.approx(bd.theorem4_settling_time(1e3, k1, k2, b), abs=1e-4)


@settings(deadline=None, max_examples=40)
@given(st.floats(1e-3, 1e6), st.floats(0.1, 10), st.floats(0.1, 10), st.floats(0.1, 0.9))
def test_theorem4_exact_time_never_exceeds_the_fixed_time_bound(x0, k1, k2, b):
    assert bd.theorem4_settling_time(x0, k1, k2, b) < bd.theorem4_bound(k1, k2, b)


def test_theorem6_ideal_bounds_are_6_16_s_for_position_and_3_48_s_for_attitude():
    assert bd.theorem6_bound(default_gains("fxt")) == pytest.approx(6.16, abs=0.005)
    assert bd.theorem6_bound(default_gains("fxt", "attitude")) == pytest.approx(3.48, abs=0.005)
    # The practical bound (k, k_o < 1, tau1 < 1) is larger.
    assert bd.theorem6_bound(default_gains("fxt"), ideal=False) > 6.16


def test_theorem6_bound_scales_with_the_predefined_time():
    g = default_gains("fxt")
    assert bd.theorem6_bound(g, ObserverParams(tp_s=1.0)) == pytest.approx(bd.theorem6_bound(g) - 1.0)


def test_theorem5_residual_is_eps_when_k3_dominates_the_perturbation_and_bigger_otherwise():
    t, x_res = bd.theorem5_bound(2.0, 2.0, 0.5, k3=0.3, eps=0.05, dbar=0.1)
    assert x_res == 0.05
    assert t == pytest.approx(2 * math.log1p(2.0 / (fn.TAU1 * 2.0)) / (0.5 * 2.0))
    _, x_res = bd.theorem5_bound(2.0, 2.0, 0.5, k3=0.0, eps=0.05, dbar=5.0, k=0.5)
    # (1-k)(tau1 k1 vpow(x*) + k2 x*) = dbar
    assert 0.5 * (fn.TAU1 * 2.0 * fn.vpow(x_res, 0.5) + 2.0 * x_res) == pytest.approx(5.0, rel=1e-9)


def test_theorem5_perturbed_law_enters_its_residual_set_within_the_bound():
    # GIVEN the smoothed law with a constant perturbation bigger than tau1 k3
    k1, k2, b, k3, eps, dbar, k = 2.0, 2.0, 0.5, 0.1, 0.05, 1.0, 0.5
    t_b, x_res = bd.theorem5_bound(k1, k2, b, k3, eps, dbar, k)

    def rhs(x):
        th = math.tanh(x / eps)
        return -k1 * abs(x) ** fn.eta(x, b) * th - k2 * x - k3 * th + dbar

    # THEN from x0 = 1e3 (either sign) x reaches |x| <= x_res before the bound
    for x0 in (1e3, -1e3):
        assert _settle(rhs, x0, 20.0, x_res) < t_b


def test_lemma1_bound_and_the_smc_and_ft_times_grow_as_documented():
    assert bd.lemma1_bound(1.0, 1.0, 2.0, 0.5) == pytest.approx(3.0)
    assert bd.smc_reaching_time(10.0, 0.3, 2.0) > bd.smc_reaching_time(1.0, 0.3, 2.0)
    assert bd.smc_reaching_time(1.0, 0.3, 2.0, dtil=0.3) == math.inf
    ts = [bd.ft_sliding_time(e, 2.0, 5 / 3) for e in (0.1, 1.0, 10.0)]
    assert np.all(np.diff(ts) > 0)


def test_bounds_reject_invalid_parameters():
    with pytest.raises(ValueError):
        bd.lemma1_bound(1.0, 1.0, 0.5, 0.5)
    with pytest.raises(ValueError):
        bd.proposition1_integral(1.0, 1.0, 1.5)
    with pytest.raises(ValueError):
        bd.theorem1_settling_time(-1.0, 2.0, 0.5)
