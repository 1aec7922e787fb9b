"""Lift-off decided by physics (control/robust.py ``LiftoffDetector``).

The replay feeds the four real PX4 v1.16 SIH take-offs (docs/real-sitl/px4-v1.16-sih_takeoff_*.csv,
from PX4's own log with the simulator's truth) to the decision exactly as the runtime would: the
thrust sent, EKF2's height and climb rate, the accelerometer. True lift-off is the log's
``true_lifted`` (the first sample with the true height above 2 cm). On these logs the land
detector and the estimate's 5 cm / 0.15 m/s test fired 0.7-1.9 s before it.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.control.robust import LiftoffCriteria, LiftoffDetector

LOGS = sorted((Path(__file__).resolve().parents[2] / "docs" / "real-sitl").glob("px4-v1.16-sih_takeoff_*.csv"))
SIH_HOVER = 0.4905     # m g / (4 SIH_T_MAX): thrust is linear in the command on SIH
SIH_TAU_S = 0.05       # SIH_T_TAU


def _replay(path: Path) -> tuple[float, float, float, str]:
    with open(path, encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t_since_arm_s"]) for r in rows])
    true_lift = float(t[next(i for i, r in enumerate(rows) if r["true_lifted"] == "1")])
    old = math.nan   # the previous rule: land detector in the air, 5 cm rise or 0.15 m/s climb
    det = LiftoffDetector(thrust_tau_s=SIH_TAU_S, g_m_s2=9.81)
    z0 = None
    for ti, r in zip(t, rows, strict=True):
        if ti < 0.0:
            continue  # before arming
        z, vz = float(r["est_z_m"]), float(r["est_vz_m_s"])
        z0 = z if z0 is None else z0
        if math.isnan(old) and (r["landed"] == "0" or z - z0 >= 0.05 or vz >= 0.15):
            old = ti
        # the log holds the body-z accelerometer only (FRD, -g at rest)
        det.update(ti, z, vz, float(r["thrust_sp"]) / SIH_HOVER, -float(r["accel_z_frd_m_s2"]))
        if det.lifted:
            break
    return true_lift, det.t_lift_s, old, det.reason


@pytest.mark.parametrize("path", LOGS, ids=[p.stem for p in LOGS])
def test_liftoff_declared_after_the_true_liftoff_and_within_0_3_s_on_real_px4_takeoffs(path):
    true_lift, declared, old, why = _replay(path)
    assert math.isfinite(declared), "lift-off never declared"
    # never before the vehicle is really 2 cm up, and at most 0.3 s later (the target)
    assert true_lift <= declared <= true_lift + 0.3, (true_lift, declared, why)
    # the replay exercises the case that matters: the old rule fired while it stood
    assert old < true_lift - 0.5


def test_the_four_real_takeoff_logs_are_present():
    assert len(LOGS) == 4


@settings(max_examples=200, deadline=None)
@given(drift_m=st.floats(0.0, 0.16), climb_m_s=st.floats(0.0, 0.25),
       thrust=st.floats(0.0, 0.89), noise=st.floats(0.0, 1.5), seed=st.integers(0, 2**16))
def test_no_liftoff_below_the_thrust_gate_whatever_the_estimate_and_accelerometer_read(
        drift_m, climb_m_s, thrust, noise, seed):
    """Below 0.9 hover thrusts the vehicle stands, whatever the estimate's ground drift (up to
    the measured 0.16 m / 0.25 m/s and beyond its thresholds) and the IMU noise say."""
    rng = np.random.default_rng(seed)
    det = LiftoffDetector(thrust_tau_s=0.05)
    for k in range(300):
        t = 0.02 * k
        # a drift well past the proof thresholds: only the thrust gate holds it
        z = (drift_m + 0.5) * min(1.0, t / 2.0)
        assert not det.update(t, z, climb_m_s + 0.5, thrust, 9.81 + noise * rng.standard_normal())


def test_the_estimates_ground_drift_before_the_thrust_comes_is_no_proof():
    """PX4 SIH's EKF2 drifts up to 0.16 m (climb reading up to 0.25 m/s) in the first second
    after arming, while the thrust is still idle; once the thrust reaches 1.2 hover thrusts with
    the vehicle still held (the accelerometer at rest, e.g. a hover thrust set too low in the
    vehicle file) and the estimate settled, nothing declares lift-off."""
    det = LiftoffDetector(thrust_tau_s=0.05)
    for k in range(200):
        t = 0.02 * k
        drift = 0.16 * min(1.0, t / 0.64)
        climb = 0.25 if t < 0.64 else 0.0
        assert not det.update(t, drift, climb, 0.0 if t < 1.0 else 1.2, 9.81), t


def test_accelerometer_declares_a_clean_liftoff_once_its_climb_beyond_the_allowance_is_proven():
    """A vehicle at rest, then 1.3 hover thrusts sent from t = 1 s, which accelerate it up at
    3 m/s^2 from the next sample on (the estimate still): beyond the 2 m/s^2 allowance the
    accelerometer proves 0.6 m/s after 0.6 s (one 20 ms sample of discretisation either way)."""
    det = LiftoffDetector(thrust_tau_s=0.0)
    t_lift = None
    for k in range(200):
        t = 0.02 * k
        if det.update(t, 0.0, 0.0, 1.3 if t >= 1.0 else 0.3, 9.81 + (3.0 if t >= 1.01 else 0.0)) \
                and t_lift is None:
            t_lift = t
    assert t_lift is not None and abs(t_lift - 1.62) <= 0.021, t_lift
    assert det.reason.startswith("accelerometer")


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**16), drift_m=st.floats(0.0, 0.16), tau_s=st.floats(0.65, 1.5),
       rate_hz=st.sampled_from([30.0, 50.0]), hover=st.floats(0.85, 1.2))
def test_a_ramp_on_the_ground_is_not_taken_for_flight_with_sih_imu_noise_and_ground_drift(
        seed, drift_m, tau_s, rate_hz, hover):
    """The ground ramp (0.5 -> 1.3 hover thrusts of the vehicle file over 2 s) on a vehicle
    whose true hover is ``hover`` of the file's; SIH's armed accelerometer noise (1.4 m/s^2 per
    sample); the estimate drifting up to 0.16 m with a climb rate up to 0.25 m/s as measured on
    PX4 SIH. Lift-off is never declared while the true height is under 2 cm."""
    rng = np.random.default_rng(seed)
    det = LiftoffDetector(thrust_tau_s=0.05)
    dt = 1.0 / rate_hz
    v = z = 0.0
    for k in range(int(4 * rate_hz)):
        t = k * dt
        u = 0.5 + 0.8 * min(1.0, t / 2.0)
        a = max(0.0, (u / hover - 1.0) * 9.81)
        v += a * dt
        z += v * dt
        drift = drift_m * (1.0 - math.exp(-t / tau_s))
        climb_bias = drift_m / tau_s * math.exp(-t / tau_s)
        if det.update(t, z + drift + 0.003 * rng.standard_normal(),
                      v + climb_bias + 0.02 * rng.standard_normal(), u,
                      9.81 + a + 1.4 * rng.standard_normal()):
            assert z >= 0.02, (t, z, det.reason)
            return


def test_without_an_accelerometer_the_estimates_climb_decides():
    det = LiftoffDetector(thrust_tau_s=0.05)
    assert not det.update(0.0, 0.0, 0.0, 1.0)
    assert not det.update(0.5, 0.05, 0.30, 1.0)  # the gate opened here, at 5 cm
    assert det.update(0.52, 0.06, 0.36, 1.0)
    assert det.reason.startswith("climb")
    assert det.update(0.54, -5.0, -1.0, 0.0), "latched"


def test_the_applied_thrust_follows_the_sent_one_through_the_motor_lag():
    det = LiftoffDetector(thrust_tau_s=0.05)
    det.update(0.0, 0.0, 0.0, 1.0)
    det.update(0.05, 0.0, 0.0, 1.0)
    assert det.applied_thrust_frac == pytest.approx(1.0 - math.exp(-1.0), rel=1e-12)


@pytest.mark.parametrize("field", ["thrust_frac", "accel_allowance_m_s2", "accel_climb_m_s", "gate_rise_m",
                                   "gate_climb_m_s", "climb_m_s", "rise_m", "accel_tau_s"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_criteria_refuse_non_positive_or_non_finite_thresholds(field, bad):
    with pytest.raises(ValueError, match=field):
        LiftoffCriteria(**{field: bad})


def test_criteria_defaults_are_the_measured_margins():
    c = LiftoffCriteria()
    assert (c.thrust_frac, c.accel_allowance_m_s2, c.accel_climb_m_s, c.gate_rise_m, c.gate_climb_m_s,
            c.climb_m_s, c.rise_m, c.accel_tau_s) == (0.9, 2.0, 0.6, 0.06, 0.1, 0.35, 0.30, 0.5)
