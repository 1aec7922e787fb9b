"""Adaptive predefined-time observer (control-law.md section 7) on a toy double integrator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.control.config import ObserverParams
from offboard_fxt.control.observer import AdaptiveObserver


def _run(obs, dist, rate_hz, duration_s=8.0, n=1):
    """Toy plant v' = a(t) + d(t) with a known a(t) = 0.5 cos(3t), integrated at 0.1 ms and
    sampled at ``rate_hz``; returns sample times, true d and dhat, each (K, n)."""
    dt_plant = 1e-4
    steps_per_sample = int(round(1.0 / (rate_hz * dt_plant)))
    v = np.zeros(n)
    obs.reset(v)
    ts, ds, dh = [], [], []
    t = 0.0
    while t < duration_s:
        for _ in range(steps_per_sample):
            tm = t + 0.5 * dt_plant
            v = v + dt_plant * (0.5 * math.cos(3 * tm) + dist(tm))
            t += dt_plant
        # the known acceleration over the interval, at its midpoint
        a_mid = np.full(n, 0.5 * math.cos(3 * (t - 0.5 / rate_hz)))
        dhat = obs.update(1.0 / rate_hz, v, a_mid)
        ts.append(t)
        ds.append(np.broadcast_to(dist(t), (n,)))
        dh.append(dhat.copy())
    return np.array(ts), np.array(ds), np.array(dh)


def test_observer_tracks_a_sine_disturbance_within_tolerance_after_tp():
    # GIVEN d = sin t on a double integrator, sampled at 1 kHz, default parameters (Tp = 2 s)
    obs = AdaptiveObserver(ObserverParams(), 1)
    t, d, dhat = _run(obs, lambda t: np.array([math.sin(t)]), 1000.0)
    err = np.abs(d[:, 0] - dhat[:, 0])
    after = t >= 2.0
    # THEN after Tp the error stays below 0.01 (2 % of the amplitude): the boundary-layer
    # residual scales with eps_o/khat * |d'| ~ 0.005/0.5 * 1 = 0.01 at worst
    assert err[after].max() < 0.01
    # AND before Tp it is larger at the start (the estimate starts at 0 with khat = 0)
    assert err[t < 0.05].max() > 0.01


def test_observer_stays_stable_and_accurate_at_a_50_hz_sample_rate():
    # GIVEN the same plant sampled at 50 Hz (20 ms; one explicit Euler step of 20 ms would be
    # unstable, since the local gain khat/eps_o is ~100 1/s)
    obs = AdaptiveObserver(ObserverParams(), 1)
    t, d, dhat = _run(obs, lambda t: np.array([math.sin(t)]), 50.0)
    err = np.abs(d[:, 0] - dhat[:, 0])
    # THEN the estimate converges: after Tp the error is the 1 kHz residual (~0.004) plus the
    # half-sample lag of a sampled estimate, dt/2 * max|d'| = 0.01, so below 0.015
    assert np.all(np.isfinite(dhat))
    assert err[t >= 2.0].max() < 0.015


def test_observer_channels_are_independent_and_vectorised():
    # GIVEN three channels with different constant disturbances
    obs = AdaptiveObserver(ObserverParams(), 3)
    dvec = np.array([0.4, -0.3, 0.0])
    t, d, dhat = _run(obs, lambda t: dvec, 500.0, duration_s=5.0, n=3)
    # THEN each channel estimates its own value (constant d: no lag residual)
    np.testing.assert_allclose(dhat[-1], dvec, atol=2e-3)


@settings(deadline=None, max_examples=30)
@given(st.floats(-5, 5), st.floats(0.0, 3.0))
def test_adaptive_gain_never_goes_negative_and_reset_zeroes_sigma(dconst, k0):
    obs = AdaptiveObserver(ObserverParams(k0=k0), 1)
    obs.reset([1.5])
    assert obs.sigma[0] == 0.0 and obs.khat[0] == k0
    v = 1.5
    for _ in range(200):
        v += 0.004 * dconst
        obs.update(0.004, [v], [0.0])
        assert obs.khat[0] >= 0.0


def test_observer_ignores_a_non_finite_sample_and_keeps_its_estimate():
    obs = AdaptiveObserver(ObserverParams(), 2)
    obs.reset([0.0, 0.0])
    v = np.zeros(2)
    for _ in range(500):
        v = v + 0.004 * np.array([0.5, -0.5])
        last = obs.update(0.004, v, [0.0, 0.0])
    out = obs.update(0.004, [float("nan"), 0.0], [0.0, 0.0])
    np.testing.assert_array_equal(out, last)


def test_observer_rejects_a_negative_time_step():
    obs = AdaptiveObserver(ObserverParams(), 1)
    obs.reset([0.0])
    with pytest.raises(ValueError, match="dt_s"):
        obs.update(-0.01, [0.0], [0.0])
