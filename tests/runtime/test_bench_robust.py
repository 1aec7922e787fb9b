"""The robustness benchmark's spectrum check finds a real peak and ignores a smooth command."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

_SPEC = importlib.util.spec_from_file_location(
    "bench_robust", Path(__file__).resolve().parents[2] / "scripts" / "bench_robust.py")
B = importlib.util.module_from_spec(_SPEC)
sys.modules["bench_robust"] = B  # its dataclasses look their module up
_SPEC.loader.exec_module(B)


def test_a_5hz_ripple_on_noise_is_a_peak_at_5hz_and_plain_noise_is_not():
    """GIVEN 60 s at 30 Hz of white noise (std 0.01) with and without a 5 Hz sine of amplitude 0.02
    WHEN the spectrum check runs (floor 0.005 RMS)
    THEN the sine stands > 10 dB over its neighbourhood at 5 Hz (within one 0.25 Hz bin) and the
    noise alone stays under 10 dB (Welch averages 29 segments: a bin's spread is ~+-2 dB)."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 60, 1 / 30)
    noise = 0.01 * rng.standard_normal(t.size)
    peak = B.spectrum_peak(t, noise + 0.02 * np.sin(2 * np.pi * 5 * t), floor_rms=0.005)
    assert peak["excess_db"] > B.SPECTRUM_PEAK_DB
    assert peak["freq_hz"] == pytest.approx(5.0, abs=0.25)
    assert peak["rms"] == pytest.approx(0.02 / np.sqrt(2), rel=0.35)  # one bin of a Hann window
    assert B.spectrum_peak(t, noise, floor_rms=0.0)["excess_db"] < B.SPECTRUM_PEAK_DB


def test_a_ripple_under_the_amplitude_floor_does_not_count_but_is_reported_raw():
    """GIVEN a 1e-4 amplitude 14 Hz ripple on an otherwise smooth command WHEN checked with the
    thrust floor (0.5 % of hover 0.6 = 0.003 RMS) THEN no bin counts, the raw peak is reported."""
    t = np.arange(0, 60, 1 / 30)
    x = 0.6 + 0.05 * np.sin(2 * np.pi * 0.1 * t) + 1e-4 * np.sin(2 * np.pi * 14 * t)
    r = B.spectrum_peak(t, x, floor_rms=B.THRUST_PEAK_FLOOR_PCT_HOVER / 100 * 0.6)
    assert r["excess_db"] == -np.inf
    assert r["raw_excess_db"] > B.SPECTRUM_PEAK_DB and r["raw_freq_hz"] == pytest.approx(14.0, abs=0.25)
