"""Helper functions, surface function Psi and the reaching law (control-law.md sections 1, 5, 8, 10)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from offboard_fxt.control import functions as fn
from offboard_fxt.control.bounds import proposition1_integral

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
exps = st.floats(0.05, 0.95)
deltas = st.floats(0.005, 0.9)
# The first example of each test may include numba compilation: no per-example deadline.
no_deadline = settings(deadline=None)


@no_deadline
@given(finite, st.floats(0.0, 3.0))
def test_sig_is_odd_finite_and_zero_at_zero(x, a):
    # GIVEN any finite x and a non-negative exponent (every exponent the laws use)
    # THEN sig is odd, finite, and sig(0) = 0
    v = fn.sig(x, a)
    assert math.isfinite(v)
    assert fn.sig(-x, a) == -v
    assert fn.sig(0.0, a) == 0.0


@pytest.mark.parametrize("a", [-1.0, -0.5, 0.0])
def test_sig_of_zero_is_zero_even_for_non_positive_exponents(a):
    # GIVEN 0^a would be inf (a < 0) or 1 (a = 0), and sign(0) = 0
    # THEN sig(0)^a is 0, never 0 * inf = NaN
    assert fn.sig(0.0, a) == 0.0


@no_deadline
@given(finite, exps)
def test_vpow_is_odd_and_matches_its_two_branches(x, b):
    # GIVEN x and 0 < b < 1
    v = fn.vpow(x, b)
    # THEN vpow is sig^(1+b) outside the unit interval, sig^(1-b) inside, and odd
    expect = math.copysign(abs(x) ** (1 + b if abs(x) >= 1 else 1 - b), x) if x else 0.0
    assert v == pytest.approx(expect, rel=1e-12)
    assert fn.vpow(-x, b) == -v


@no_deadline
@given(exps)
def test_vpow_is_continuous_at_one_with_a_slope_jump_from_1_minus_b_to_1_plus_b(b):
    # GIVEN the switch point |x| = 1
    h = 1e-7
    # THEN the values meet (1^a = 1) and the slopes are 1-b below and 1+b above
    assert fn.vpow(1 - h, b) == pytest.approx(1.0, abs=1e-6)
    assert fn.vpow(1 + h, b) == pytest.approx(1.0, abs=1e-6)
    assert fn.vpow_slope(1 - 1e-12, b) == pytest.approx(1 - b, rel=1e-9)
    assert fn.vpow_slope(1.0, b) == pytest.approx(1 + b, rel=1e-12)


@no_deadline
@given(exps, deltas)
def test_l1_l2_satisfy_the_continuity_conditions_53_and_formula_54(b, delta):
    # GIVEN l1 = (1+b) delta^-b, l2 = -b delta^-(1+b)  (eq 54)
    l1, l2 = fn.psi_l1(b, delta), fn.psi_l2(b, delta)
    assert l1 == pytest.approx((1 + b) * delta**-b, rel=1e-12)
    assert l2 == pytest.approx(-b * delta ** -(1 + b), rel=1e-12)
    # THEN (53): value and slope of the quadratic branch equal those of sig^(1-b) at delta
    assert l1 * delta + l2 * delta**2 == pytest.approx(delta ** (1 - b), rel=1e-10)
    assert l1 + 2 * l2 * delta == pytest.approx((1 - b) * delta**-b, rel=1e-10)


@no_deadline
@given(exps, deltas)
def test_psi_and_its_slope_are_continuous_at_delta(b, delta):
    # GIVEN points just inside and just outside |e| = delta
    h = delta * 1e-9
    # THEN Psi and Psi' agree on both sides (Psi is C1 at delta); the tolerance is the
    # first-order change over h with slopes of order delta^-b
    tol = 10 * h * (1 + b) * delta**-b + 1e-12
    assert fn.psi_fn(delta - h, b, delta) == pytest.approx(fn.psi_fn(delta + h, b, delta), abs=tol)
    slope_in, slope_out = fn.psi_slope(delta - h, b, delta), fn.psi_slope(delta + h, b, delta)
    assert slope_in == pytest.approx(slope_out, rel=1e-6)


@no_deadline
@given(finite, exps, deltas)
def test_psi_is_odd(e, b, delta):
    assert fn.psi_fn(-e, b, delta) == -fn.psi_fn(e, b, delta)


@no_deadline
@given(st.floats(1e-12, 1.0), st.sampled_from([-1.0, 1.0]), exps, deltas)
def test_psi_over_e_lies_between_delta_pow_minus_b_and_1_plus_b_times_it_inside_delta(u, sgn, b, delta):
    # GIVEN 0 < |e| <= delta (not subnormal: there e * l1 itself loses its relative precision)
    e = sgn * u * delta
    r = fn.psi_fn(e, b, delta) / e
    # THEN delta^-b <= Psi(e)/e <= (1+b) delta^-b  (section 10)
    assert delta**-b * (1 - 1e-12) <= r <= (1 + b) * delta**-b * (1 + 1e-12)


@no_deadline
@given(st.floats(-0.999999, 0.999999), exps, deltas)
def test_psi_slope_is_positive_and_bounded_below_one_so_the_surface_is_nonsingular(e, b, delta):
    # GIVEN |e| < 1 (including e = 0 where the singular surface (42) blows up)
    s = fn.psi_slope(e, b, delta)
    # THEN 0 < Psi'(e) <= (1+b) delta^-b
    assert 0 < s <= (1 + b) * delta**-b * (1 + 1e-12)


def test_singular_factor_of_42_grows_without_bound_as_the_error_shrinks():
    # GIVEN the singular surface (42): factor (1-b)|e|^-b
    # THEN it grows like |e|^-b, which is why (51) replaces it, and stays finite at e = 0
    b = 0.5
    assert fn.vpow_slope(1e-6, b) == pytest.approx(0.5 * 1e3)
    assert fn.vpow_slope(0.0, b) == pytest.approx(0.5 * fn.SINGULAR_FLOOR**-0.5)
    assert math.isfinite(fn.vpow_slope(0.0, b))


@no_deadline
@given(st.floats(-1e3, 1e3), st.floats(1e-4, 10.0))
def test_lemma2_tanh_inequality_holds_with_zeta(x, eps):
    # GIVEN any x and eps > 0
    gap = abs(x) - x * math.tanh(x / eps)
    # THEN 0 <= |x| - x tanh(x/eps) <= zeta eps (Lemma 2); rounding allowance of a few ulp of |x|
    assert -1e-12 * (1 + abs(x)) <= gap <= fn.ZETA * eps + 1e-12 * (1 + abs(x))


def test_zeta_is_the_root_of_zeta_equals_exp_minus_zeta_plus_one_and_the_max_of_y_one_minus_tanh():
    assert fn.ZETA == pytest.approx(math.exp(-(fn.ZETA + 1)), abs=1e-15)
    y = np.linspace(0, 5, 200001)
    assert np.max(y * (1 - np.tanh(y))) == pytest.approx(fn.ZETA, abs=1e-9)


@pytest.mark.parametrize("k1,k2,b", [(2.0, 2.0, 0.5), (1.0, 1.0, 0.5), (5.0, 0.3, 0.2), (0.5, 7.0, 0.8)])
def test_proposition1_integral_matches_scipy_quad(k1, k2, b):
    # GIVEN the closed form 2 ln(1 + k2/k1)/(b k2)
    def f(x):
        return 1.0 / (k1 * fn.vpow(x, b) + k2 * x)

    inner, _ = quad(f, 0, 1, limit=200)
    outer, _ = quad(f, 1, np.inf, limit=200)
    # THEN each half equals ln(1 + k2/k1)/(b k2) and the sum equals the formula
    half = math.log1p(k2 / k1) / (b * k2)
    assert inner == pytest.approx(half, rel=1e-7)
    assert outer == pytest.approx(half, rel=1e-7)
    assert proposition1_integral(k1, k2, b) == pytest.approx(inner + outer, rel=1e-7)


def test_proposition1_tends_to_2_over_b_k1_as_k2_vanishes():
    assert proposition1_integral(2.0, 1e-9, 0.5) == pytest.approx(2.0, rel=1e-6)
    assert proposition1_integral(2.0, 0.0, 0.5) == 2.0


@no_deadline
@given(st.floats(-1e3, 1e3))
def test_reaching_term_is_odd_and_has_the_sign_of_s(s):
    r = fn.reaching(s, 2.0, 2.0, 0.5, 0.3, 0.05)
    assert r == -fn.reaching(-s, 2.0, 2.0, 0.5, 0.3, 0.05)
    assert r * s >= 0


def test_command_filter_is_at_rest_on_its_input_and_critically_damped():
    # GIVEN the filter at its input with zero rate
    assert fn.command_filter_rhs(0.2, 0.0, 0.2, 40.0, 1.0) == 0.0
    # THEN with zf = 1 a step response never overshoots (critical damping)
    x, v, dt = 0.0, 0.0, 1e-4
    peak = 0.0
    for _ in range(5000):
        a = fn.command_filter_rhs(x, v, 1.0, 40.0, 1.0)
        v += dt * a
        x += dt * v
        peak = max(peak, x)
    assert x == pytest.approx(1.0, abs=1e-6)
    assert peak <= 1.0 + 1e-6


# ---------------------------------------------------------------- horizontal slope scale
def _fxt_gains():
    from offboard_fxt.control.tuning import flight_gains

    return flight_gains(0.05, 0.19, velocity_noise_m_s=0.02).gains


@settings(max_examples=100, deadline=None)
@given(frac=st.floats(0.05, 1.0))
def test_scaled_fxt_gains_move_both_local_slopes_by_the_scale_and_keep_the_robustness_margin(frac):
    """Near the origin the FxT channel is a PD loop with slopes L (surface) and K (reaching):
    scaling both by the same factor moves its double pole by it; k3 (the margin for what the
    observer leaves) and the shape exponents stay."""
    from offboard_fxt.control.bounds import fxt_local_gain
    from offboard_fxt.control.config import FxtGains
    from offboard_fxt.control.tuning import reaching_slope

    gains = _fxt_gains()
    g = fn.gains_array(fn.KIND_FXT, gains)
    out = fn.scale_slopes(fn.KIND_FXT, g, frac)
    scaled = FxtGains(*out[:9])
    assert fxt_local_gain(scaled) == pytest.approx(frac * fxt_local_gain(gains), rel=1e-12)
    assert reaching_slope(scaled) == pytest.approx(frac * reaching_slope(gains), rel=1e-12)
    for name in ("b", "delta", "br", "k3"):
        assert getattr(scaled, name) == getattr(gains, name)
    np.testing.assert_array_equal(g, fn.gains_array(fn.KIND_FXT, gains))
    buf = np.full(9, np.nan)
    assert fn.scale_slopes(fn.KIND_FXT, g, frac, out=buf) is (buf if frac != 1.0 else g)
    if frac != 1.0:
        np.testing.assert_array_equal(buf, out)


def test_slope_scale_of_one_or_of_a_law_without_a_linear_slope_returns_the_gains_as_they_are():
    g = fn.gains_array(fn.KIND_FXT, _fxt_gains())
    assert fn.scale_slopes(fn.KIND_FXT, g, 1.0) is g
    ft = np.array([1.0, 1.5, 0.3, 2.0, 0.05, 0, 0, 0, 0])
    assert fn.scale_slopes(fn.KIND_FT, ft, 0.5) is ft
    smc = np.array([2.0, 0.3, 2.0, 0.05, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(fn.scale_slopes(fn.KIND_SMC_TANH, smc, 0.5)[:4], [1.0, 0.3, 1.0, 0.1])


@pytest.mark.parametrize("frac", [0.0, -0.5, float("nan"), float("inf")])
def test_slope_scale_refuses_a_scale_that_is_not_a_positive_number(frac):
    with pytest.raises(ValueError, match="slope scale"):
        fn.scale_slopes(fn.KIND_FXT, fn.gains_array(fn.KIND_FXT, _fxt_gains()), frac)


@settings(max_examples=100, deadline=None)
@given(e=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
       de=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3), yaw=st.floats(-3.0, 3.0),
       frac=st.floats(0.1, 1.0))
def test_the_horizontal_gains_act_on_north_and_east_only(e, de, yaw, frac):
    """position_law_hv with one gain vector for both is position_law; with softer horizontal
    gains the vertical channel's law and sliding variable are those of the full gains and the
    horizontal ones those of the softer gains on all three axes."""
    g = fn.gains_array(fn.KIND_FXT, _fxt_gains())
    soft = fn.scale_slopes(fn.KIND_FXT, g, frac)
    lim = np.array([0.6, 2.0, 0.0, 30.0, 0.6])
    args = (np.array(e), np.array(de), np.zeros(3), yaw, np.zeros(3))

    def law(fun, *gains):
        u, s = np.empty(3), np.empty(3)
        fun(fn.KIND_FXT, *gains, lim, 1.0, 9.81, *args, u, s)
        return u, s

    u_pl, s_pl = law(fn.position_law, g)
    u_same, s_same = law(fn.position_law_hv, g, g)
    np.testing.assert_array_equal(u_pl, u_same)
    np.testing.assert_array_equal(s_pl, s_same)
    _, s_hv = law(fn.position_law_hv, soft, g)
    _, s_soft = law(fn.position_law, soft)
    assert s_hv[2] == s_pl[2]
    np.testing.assert_array_equal(s_hv[:2], s_soft[:2])
