"""The plant's disturbances (sitl_plant.disturbance) agree with the paper's formula and with the
controller's generator (offboard_fxt.disturbances), which the plant does not import."""

from __future__ import annotations

import math

import numpy as np
import pytest

from offboard_fxt import disturbances as ctrl
from sitl_plant import disturbance as plant


def test_case1_is_eq_75():
    # GIVEN control-law.md section 13's case 1 written out WHEN sampled THEN the plant agrees
    t = np.linspace(0.0, 30.0, 301)
    ref = np.column_stack([0.5 * np.sin(t), 0.5 * np.cos(t), 0.3 * np.sin(0.5 * t) + 0.2,
                           0.5 * np.sin(t), 0.5 * np.cos(t), 0.3 * np.sin(0.5 * t)])
    assert np.array_equal(plant.case1(t), ref)
    assert np.allclose(plant.case1(t), ctrl.case1(t), rtol=0, atol=1e-15)


@pytest.mark.parametrize("fc_hz, std, n", [(2.0, 0.2, 6), (0.5, 0.7, 3)])
def test_band_limited_noise_is_the_controllers_realisation(fc_hz, std, n):
    # GIVEN the same seed and parameters WHEN both generate THEN the same numbers: the plant
    # discretises by the matrix exponential and scales by the Lyapunov variance, the controller
    # by cont2discrete and the impulse-response energy; measured difference 3e-15, bound 1e-12
    # (rounding only: the truncated impulse response of the latter is below 1e-300)
    a = plant.band_limited_noise(20.0, 7, fc_hz=fc_hz, std=std, n_channels=n)
    b = ctrl.band_limited_noise(20.0, 7, fc_hz=fc_hz, std=std, n_channels=n)
    assert a.shape == b.shape
    assert np.abs(a - b).max() < 1e-12


def test_band_limited_noise_statistics_and_prefix():
    # GIVEN a long realisation THEN its standard deviation is the asked 0.2 (about 1800 samples
    # of correlation time 2/wc = 0.16 s per 300 s: sampling error of the std ~ 2-3 %, 10 % bound)
    # and a shorter run with the same seed is its prefix
    x = plant.band_limited_noise(300.0, 1)
    assert np.std(x, axis=0) == pytest.approx(np.full(6, 0.2), rel=0.1)
    assert np.array_equal(plant.band_limited_noise(10.0, 1), x[: len(plant.band_limited_noise(10.0, 1))])


@pytest.mark.parametrize("case", ["1", "2"])
def test_case_table_matches_the_controllers_table(case):
    t = plant.case_table(case, 12.0, seed=3, dt_s=0.005)
    c = ctrl.make_disturbance(case, 12.0, seed=3, dt_s=0.005)
    assert t.shape == c.values.shape
    assert np.abs(t - c.values).max() < 1e-12


def test_unknown_case_is_refused():
    with pytest.raises(ValueError, match="unknown disturbance case"):
        plant.case_table("3", 1.0)
    assert math.isfinite(plant.case_table("1", 1.0).sum())
