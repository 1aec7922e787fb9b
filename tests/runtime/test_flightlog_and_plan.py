"""Flight log round trip, metrics, and the mission -> plan mapping with its exact limits."""

import math
from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.flightlog import FlightLog, read_log, tracking_metrics
from offboard_fxt.runtime.plan import PX4_THR_MIN, plan_from_mission

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_log_round_trip_keeps_config_header_and_columns(tmp_path):
    # GIVEN a log with a config header and two rows, one with empty controller columns
    log = FlightLog(tmp_path, {"mission": "m", "hover": 0.6})
    log.row({"t_s": 1.0, "phase": "streaming", "x_m": 0.5})
    log.row({"t_s": 1.1, "phase": "tracking", "x_m": 0.6, "xd_m": 0.7, "saturated": True})
    log.close()
    # WHEN read back
    cfg, cols = read_log(tmp_path)
    # THEN the header config and the values are intact, empties are NaN
    assert cfg == {"mission": "m", "hover": 0.6}
    np.testing.assert_allclose(cols["t_s"], [1.0, 1.1])
    assert list(cols["phase"]) == ["streaming", "tracking"]
    assert math.isnan(cols["xd_m"][0]) and cols["xd_m"][1] == pytest.approx(0.7)
    assert cols["saturated"][1] == 1.0


def test_tracking_metrics_rmse_peak_and_settle():
    # GIVEN an error of 0.3 m for 1 s, then 0.05 m for 3 s (10 Hz ticks)
    t = np.arange(0, 4.0, 0.1)
    e = np.where(t < 1.0, 0.3, 0.05)
    m = tracking_metrics(t, e, np.ones(t.size, bool), settle_band_m=0.1)
    # THEN RMSE is the quadratic mean, the peak 0.3, and it settles at t = 1.0 s
    assert m["rmse_m"] == pytest.approx(math.sqrt((10 * 0.09 + 30 * 0.0025) / 40))
    assert m["peak_m"] == 0.3 and m["settle_s"] == pytest.approx(1.0)
    # AND an error that ends outside the band has no settle time
    assert math.isnan(tracking_metrics(t, e[::-1], np.ones(t.size, bool), 0.1)["settle_s"])


def test_paper_helix_plan_uses_the_airframe_hover_and_exact_limits():
    # GIVEN the shipped paper mission (x500 airframe: 2 kg, hover 0.60, 35 deg)
    plan = plan_from_mission(load_mission(str(MISSIONS / "paper_helix.yaml")))
    # THEN the thrust model and the supervisor carry exactly these values
    assert (plan.thrust.mass_kg, plan.thrust.hover_thrust) == (2.0, 0.6)
    assert plan.thrust.thr_min == PX4_THR_MIN == 0.12
    assert plan.thrust.thr_max == 1.0
    assert plan.safety.max_tilt_rad == pytest.approx(math.radians(35.0))
    assert plan.safety.max_pos_error_m == 1.5 and plan.safety.telemetry_timeout_s == 0.5
    assert plan.safety.fault_action == "land"
    # AND a hover override is honoured
    assert plan_from_mission(load_mission(str(MISSIONS / "paper_helix.yaml")),
                             hover_thrust=0.5).thrust.hover_thrust == 0.5
