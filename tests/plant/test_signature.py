"""The plant against the real vehicle: today's controller on sih_quadx fails as on PX4 SIH.

A plant that cannot show a failure that exists cannot prove its fix. Flown on real PX4 v1.16 SIH
(``shared/data/real-sitl/px4-v1.16-sih_paper_helix_fxt.csv``), the shipped helix with today's
gains limit-cycles: thrust bang-bang at 3.05-3.28 Hz (thrust std 0.31), 38 % saturated ticks,
the vertical acceleration 81.6-86.8 deg behind the thrust command at the cycle frequency
(:func:`sitl_plant.analysis.limit_cycle` on the helix segment, the tracking and the landing
phases; the issue quotes 79-81 deg by its own method). The flights here are in process (``offboard_fxt.runtime.inprocess``,
the plant's reported estimate at 30 Hz, no link impairment), deterministic and a few seconds long;
the controller configuration is pinned in ``tests/plant/missions/paper_helix_legacy.yaml``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.inprocess import fly_in_process
from offboard_fxt.runtime.plan import plan_from_mission
from sitl_plant.analysis import limit_cycle

LEGACY = Path(__file__).parent / "missions" / "paper_helix_legacy.yaml"


@pytest.fixture(scope="module")
def plan():
    return plan_from_mission(load_mission(str(LEGACY)))


def _after_takeoff(out: dict) -> np.ndarray:
    return out["segment"] != "takeoff"


def test_todays_controller_on_sih_quadx_shows_px4_sihs_thrust_limit_cycle(plan):
    # GIVEN today's controller configuration (pinned mission) and PX4 SIH's quadx with its
    # reporting model, calm air, no link impairment
    out = fly_in_process(plan, disturbance="none", airframe="sih_quadx", seed=1)
    m = _after_takeoff(out)
    # WHEN the thrust command after take-off is analysed (Welch, 0.12 Hz bins)
    cyc = limit_cycle(out["t_s"][m], out["thrust_norm"][m], out["vel_enu_m_s"][m, 2])
    sat = float(np.mean(out["saturated"][m]))
    # THEN it is the real vehicle's signature: a thrust limit cycle at 2.5-3.5 Hz (PX4 SIH
    # 3.28 Hz) with more than 10 % of the ticks saturated (PX4 SIH 38 %), thrust swinging
    # between its limits (std > 0.2; PX4 SIH 0.31), and vertical acceleration lagging the thrust
    # by 75-90 deg at the cycle (PX4 SIH 81.6-86.8 deg, same measurement)
    assert 2.5 <= cyc["freq_hz"] <= 3.5, cyc
    assert sat > 0.10, sat
    assert cyc["thrust_std"] > 0.2, cyc
    assert 75.0 <= cyc["phase_lag_deg"] <= 90.0, cyc


def test_todays_controller_on_x500_without_reporting_model_stays_clean(plan):
    # GIVEN the same configuration on the bundled x500 (truth reported, no IMU noise), calm
    out = fly_in_process(plan, disturbance="none", airframe="x500", seed=1)
    m = _after_takeoff(out)
    # THEN it tracks as today: no saturated tick, thrust steady (std < 0.02), RMSE < 2 cm
    assert int(np.sum(out["saturated"][m])) == 0
    assert float(np.std(out["thrust_norm"][m])) < 0.02
    assert out["rmse_m"] < 0.02, out["rmse_m"]
