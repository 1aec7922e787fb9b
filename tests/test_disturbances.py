"""Disturbances of control-law.md section 13."""

import numpy as np

from offboard_fxt.disturbances import band_limited_noise, case1, make_disturbance


def test_case1_is_eq_75():
    # GIVEN t = pi/2 THEN d_x = 0.5 sin t, d_z = 0.3 sin(t/2) + 0.2, d_psi = 0.3 sin(t/2)
    d = case1(np.pi / 2)
    np.testing.assert_allclose(d, [0.5, 0.0, 0.3 * np.sin(np.pi / 4) + 0.2, 0.5, 0.0,
                                   0.3 * np.sin(np.pi / 4)], atol=1e-15)


def test_case2_noise_is_reproducible_and_a_shorter_run_is_a_prefix_of_a_longer_one():
    # GIVEN the same seed WHEN two durations are generated THEN the common part is identical,
    # so every controller and every run length sees the same realisation.
    a = band_limited_noise(20.0, seed=1)
    b = band_limited_noise(60.0, seed=1)
    np.testing.assert_array_equal(a, b[: len(a)])
    assert not np.allclose(a, band_limited_noise(20.0, seed=2))


def test_case2_noise_has_the_specified_standard_deviation_over_a_long_run():
    # The process is correlated over ~1/(2 pi 2 Hz) = 0.08 s, so 2000 s hold ~25k independent
    # samples per channel: the sample std is within ~1 % of 0.2; 4 % leaves room for all 6 channels.
    x = band_limited_noise(2000.0, seed=3)
    np.testing.assert_allclose(x.std(axis=0), 0.2, rtol=0.04)
    np.testing.assert_allclose(x.mean(axis=0), 0.0, atol=0.01)


def test_table_interpolates_linearly_and_holds_past_the_end():
    d = make_disturbance(1, 1.0, dt_s=1e-3)
    np.testing.assert_allclose(d(0.5), case1(0.5), atol=1e-6)
    np.testing.assert_allclose(d(100.0), d.values[-1])
