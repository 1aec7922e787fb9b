"""Flight log round trip, metrics, and the mission -> plan mapping with its exact limits."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.control.config import THR_MIN_NORM
from offboard_fxt.control.thrust import DEFAULT_FLOOR_HOVERS
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.flightlog import COLUMNS, FlightLog, read_log, tracking_metrics
from offboard_fxt.runtime.plan import plan_from_mission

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


def _strict_json(text: str):
    """Parse as a strict JSON parser does: NaN / Infinity are not JSON (RFC 8259)."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_flight_csv_is_a_plain_csv_every_reader_gets_every_column_of(tmp_path):
    """GIVEN a flight log with a configuration and rows (some cells empty)
    THEN flight.csv starts with its header row (no ``#`` lines, which made
    ``pandas.read_csv`` see one column), so the standard csv reader gets every column by name;
    the configuration is in the sidecar flight.meta.json, strict JSON, with the column list.
    (pandas is not a dependency: the csv module parses the same RFC 4180 layout.)"""
    log = FlightLog(tmp_path, {"mission": "m", "limit": float("inf"), "gain": float("nan")})
    log.row({"t_s": 1.0, "phase": "streaming", "x_m": 0.5})
    log.row({"t_s": 1.1, "phase": "tracking", "x_m": 0.6, "xd_m": 0.7})
    log.close()
    text = (tmp_path / "flight.csv").read_text()
    assert text.splitlines()[0] == ",".join(COLUMNS)
    with (tmp_path / "flight.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and list(rows[0]) == list(COLUMNS)
    assert rows[1]["xd_m"] == "0.7" and rows[0]["xd_m"] == ""
    meta = _strict_json((tmp_path / "flight.meta.json").read_text())
    assert meta["columns"] == list(COLUMNS)
    assert meta["config"] == {"mission": "m", "limit": None, "gain": None}
    # AND read_log still gives the configuration back
    cfg, cols = read_log(tmp_path / "flight.csv")
    assert cfg["mission"] == "m" and cols["x_m"].tolist() == [0.5, 0.6]


def test_logs_of_the_earlier_layout_with_hash_header_lines_still_read(tmp_path):
    """GIVEN a flight.csv written by an earlier version (``# config: {...}`` line, then the CSV)
    THEN read_log reads its configuration and columns."""
    (tmp_path / "flight.csv").write_text('# offboard-fxt flight log\n# config: {"mission": "old"}\n'
                                         "t_s,phase,x_m\n1.0,tracking,0.25\n")
    cfg, cols = read_log(tmp_path)
    assert cfg == {"mission": "old"} and cols["x_m"].tolist() == [0.25]


def test_summary_json_is_strict_json_with_null_for_missing_values(tmp_path):
    """GIVEN a summary with values that do not exist (NaN RMSE of a flight that never tracked,
    a NaN numpy scalar, an infinite gap)
    THEN summary.json parses with a strict JSON parser and those values are null (before: bare
    ``NaN``, which strict parsers such as JavaScript's JSON.parse or jq refuse)."""
    log = FlightLog(tmp_path, {"mission": "m"})
    log.close()
    path = log.write_summary({"ok": False, "tracking": {"rmse_m": math.nan, "peak_m": np.float64("nan")},
                              "link": {"gap_s": math.inf, "p": [1.0, math.nan]}, "n": np.int64(3)})
    data = _strict_json(path.read_text())
    assert data == {"ok": False, "tracking": {"rmse_m": None, "peak_m": None},
                    "link": {"gap_s": None, "p": [1.0, None]}, "n": 3}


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
    # the floor is 0.2 of the weight, which on the x500 (hover 0.6) is PX4's MPC_THR_MIN 0.12
    assert plan.thrust.thr_min == pytest.approx(DEFAULT_FLOOR_HOVERS * 0.6) == THR_MIN_NORM == 0.12
    assert plan.thrust.thr_max == 1.0
    assert plan.safety.max_tilt_rad == pytest.approx(math.radians(35.0))
    assert plan.safety.max_pos_error_m == 1.5 and plan.safety.telemetry_timeout_s == 0.5
    assert plan.safety.fault_action == "land"
    # AND a hover override is honoured
    assert plan_from_mission(load_mission(str(MISSIONS / "paper_helix.yaml")),
                             hover_thrust=0.5).thrust.hover_thrust == 0.5
