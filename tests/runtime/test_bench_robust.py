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


def _flight(thrust, tilt_rad, sat, t):
    """A flight's series as the bench reads it from a log: 2 s take-off then tracking."""
    seg = np.where(t < 2.0, "takeoff", "helix").astype(object)
    return {"t_s": t, "thrust_norm": thrust, "segment": seg, "tilt_rad": tilt_rad,
            "saturated": sat, "err_m": np.zeros_like(t), "khat": np.zeros((t.size, 3))}


def test_a_thrust_limit_cycle_fails_the_spectrum_std_and_saturation_checks():
    """GIVEN 40 s at 30 Hz of a 3 Hz thrust bang-bang between 0.1 and 1.0 (hover 0.49, what the
    paper's gains do on the SIH quadx) with a 3 Hz tilt wobble of 3 deg, saturated at the extremes
    WHEN the bench's flight metrics run
    THEN the spectrum check fails with the worst peak > 10 dB (thrust at an odd harmonic of 3 Hz,
    tilt at 3 Hz), the thrust std is far over 5 % of
    hover (a square wave of half-amplitude 0.45 has std 0.45 = 92 % of 0.49) and the saturated
    share is the share of ticks at the limits."""
    t = np.arange(0, 40, 1 / 30)
    sq = np.sign(np.sin(2 * np.pi * 3.0 * t + 0.1))
    thrust = 0.55 + 0.45 * sq
    tilt = np.radians(5.0 + 3.0 * np.sin(2 * np.pi * 3.0 * t))
    m = B.series_metrics(_flight(thrust, tilt, np.abs(sq) > 0.5, t), hover_thrust=0.49)
    assert not m["spectrum_ok"] and m["spectrum_peak_db"] > B.SPECTRUM_PEAK_DB
    # a square wave's power sits in its odd harmonics (3, 9, 15 Hz at 30 Hz sampling); the worst
    # excess over the neighbourhood may be any of them, the tilt sine's only at 3 Hz
    assert min(abs(m["spectrum_thrust"]["freq_hz"] - h) for h in (3.0, 9.0, 15.0)) <= 0.25
    assert m["spectrum_tilt"]["excess_db"] > B.SPECTRUM_PEAK_DB
    assert m["spectrum_tilt"]["freq_hz"] == pytest.approx(3.0, abs=0.25)
    assert m["thrust_std_pct_hover"] == pytest.approx(100 * 0.45 / 0.49, rel=0.02)
    assert m["saturated_pct"] == pytest.approx(100.0)


def test_a_smooth_tracking_command_passes_the_spectrum_std_and_saturation_checks():
    """GIVEN 40 s at 30 Hz of hover thrust 0.6 with a 0.08 Hz manoeuvre (amplitude 0.02) and
    0.001 white noise, and a 0.08 Hz tilt of 4 deg, never saturated
    WHEN the bench's flight metrics run
    THEN no peak above 1 Hz counts (the manoeuvre is below 1 Hz; noise is under the 0.5 %-of-hover
    floor), the thrust std is 0.02/sqrt(2) = 2.4 % of hover (< 5 %) and 0 % is saturated."""
    rng = np.random.default_rng(5)
    t = np.arange(0, 40, 1 / 30)
    thrust = 0.6 + 0.02 * np.sin(2 * np.pi * 0.08 * t) + 0.001 * rng.standard_normal(t.size)
    tilt = np.radians(4.0 * (1 + np.sin(2 * np.pi * 0.08 * t)) / 2)
    m = B.series_metrics(_flight(thrust, tilt, np.zeros(t.size, bool), t), hover_thrust=0.6)
    assert m["spectrum_ok"]
    assert m["thrust_std_pct_hover"] == pytest.approx(100 * 0.02 / np.sqrt(2) / 0.6, rel=0.15)
    assert m["thrust_std_pct_hover"] < B.THRUST_STD_MAX_PCT_HOVER
    assert m["saturated_pct"] == 0.0


def _row(airframe, rmse, pid_rmse, impaired_rmse, overshoot=0.01, sat=0.0, std=2.0, spec=True):
    main = {"completed": True, "rmse_m": rmse, "saturated_pct": sat, "thrust_std_pct_hover": std,
            "spectrum_ok": spec, "takeoff": {"overshoot_m": overshoot}, "case": "main",
            "config": "after", "airframe": airframe, "mission": "paper_helix"}
    pid = dict(main, case="pid", rmse_m=pid_rmse)
    imp = dict(main, case="impaired", rmse_m=impaired_rmse)
    step = dict(main, case="step1m", step_settled=True, khat_under_bound=True)
    return B.summarise([main, pid, imp, step])[0]


def test_targets_are_judged_against_the_stated_limits_per_airframe():
    """GIVEN summarised rows WHEN the targets are checked THEN 15 mm on x500 meets the 2 cm RMSE
    target, 30 mm meets it on the ArduCopter-like quad (5 cm) but not on sih_quadx (2 cm); a
    ratio to pid of 0.4 misses 1/3; an impaired RMSE 2.5x the clean one misses 2x; a 0.2 m
    take-off overshoot and 1.5 % saturated ticks miss their limits."""
    ok = _row("x500", 0.015, 0.30, 0.02)["targets"]
    assert all(ok.values()), ok
    assert _row("arducopter_quad", 0.030, 0.30, 0.04)["targets"]["rmse"]
    assert not _row("sih_quadx", 0.030, 0.30, 0.04)["targets"]["rmse"]
    assert not _row("x500", 0.015, 0.0375, 0.02)["targets"]["rmse_over_pid"]
    assert not _row("x500", 0.015, 0.30, 0.0375)["targets"]["impaired"]
    bad = _row("x500", 0.015, 0.30, 0.02, overshoot=0.2, sat=1.5)["targets"]
    assert not bad["takeoff_overshoot"] and not bad["saturated"]
