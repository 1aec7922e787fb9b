"""Steady flight on PX4 SIH's quadx (in process, sih_quadx_ekf2: EKF2's fitted estimate error): with a 3 deg activity
budget the gain rule keeps the attitude activity in holds within PX4's own, without one (the
default, the pole where the lags put it) it does not, and what the budget costs in tracking is
bounded."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from offboard_fxt.flights.mission import fly_in_process
from offboard_fxt.mission.loader import load_mission, parse_mission_text
from offboard_fxt.runtime.activity import hold_activity
from offboard_fxt.runtime.plan import plan_from_mission

HOLDS = Path(__file__).parent / "missions" / "holds.yaml"


def _no_budget():
    """The same mission without ``loop.tilt_activity_max_deg``: the default gains (alpha 0.55)."""
    doc = yaml.safe_load(HOLDS.read_text())
    del doc["loop"]["tilt_activity_max_deg"]
    return parse_mission_text(yaml.safe_dump(doc), str(HOLDS))


def _fly(mission) -> tuple:
    r = fly_in_process(plan_from_mission(mission), disturbance="none", airframe="sih_quadx_ekf2", seed=1)
    return hold_activity(r["t_s"], r["segment"], r["roll_cmd_rad"], r["pitch_cmd_rad"]), r["rmse_m"]


@pytest.fixture(scope="module")
def flights():
    shipped = load_mission(str(HOLDS))
    plain = _no_budget()
    assert plain.controller.derived.alpha == 0.55
    return shipped, _fly(shipped), _fly(plain)


def test_a_3deg_activity_budget_holds_sih_quadx_ekf2_within_px4s_own_attitude_activity(flights):
    # GIVEN the bundled sih_quadx_ekf2 vehicle (EKF2's measured noise, gains: auto, velocity: auto),
    # loop.tilt_activity_max_deg 3 and two 20 s holds, calm air, the plant's PX4 SIH estimate
    # (on which the lag-only loop measures as on the real PX4 SIH: roll ~5 deg)
    shipped, (act, _), (lag, _) = flights
    d = shipped.controller.derived
    assert shipped.loop.options.velocity == "fused" and 0.26 < d.alpha < 0.27
    # WHEN flown in process THEN the roll and pitch commands vary by at most 3 deg in the holds
    # (PX4's own position controller on PX4 SIH: 3.1 deg). The rule predicts 2.8 deg for the
    # plant's noise (its vehicle file states EKF2's, 7 % above the plant's); 40 s of holds
    # measured 2.82-2.91 deg over seeds 1-4, so the bound is the target itself, not widened
    assert act.n_holds == 2 and act.duration_s > 38.0
    assert act.roll_std_deg <= 3.0 and act.pitch_std_deg <= 3.0, act
    # ... and the same flight without the budget (the lag-only pole, the default) is as busy as
    # the real one: above 4.5 deg (measured 5.29-5.57 over seeds 1-4; PX4 SIH 5.0), so the test
    # fails on that loop
    assert lag.roll_std_deg > 4.5, lag


def test_the_gentler_holds_cost_a_bounded_part_of_the_tracking(flights):
    # GIVEN the same two flights WHEN the RMSE after take-off (against the estimate, landing
    # included) is compared THEN the budget's gentle pole tracks within 35 % of the lag-only
    # one and within 6 cm: measured 47-49 mm against 36-40 mm over seeds 1-4 (ratio 1.22-1.31; the
    # loop follows its estimate's wander less stiffly), the price of the activity target
    _, (_, rmse), (_, rmse_lag) = flights
    assert rmse <= 1.35 * rmse_lag, (rmse, rmse_lag)
    assert rmse <= 0.06, rmse
