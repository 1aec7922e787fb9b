"""The plant against the real vehicle: today's controller on sih_quadx fails as on PX4 SIH.

A plant that cannot show a failure that exists cannot prove its fix. Flown on real PX4 v1.16 SIH
(``docs/real-sitl/px4-v1.16-sih_paper_helix_fxt.csv``), the shipped helix with today's
gains limit-cycles: thrust bang-bang at 3.05-3.28 Hz (thrust std 0.31), 38 % saturated ticks,
the vertical acceleration 81.6-86.8 deg behind the thrust command at the cycle frequency
(:func:`sitl_plant.analysis.limit_cycle` on the helix segment, the tracking and the landing
phases; the issue quotes 79-81 deg by its own method). The flights here are in process (``offboard_fxt.flights.mission``,
the plant's reported estimate at 30 Hz, no link impairment), deterministic and a few seconds long;
the controller configuration is pinned in ``tests/plant/missions/paper_helix_legacy.yaml``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.flights.mission import fly_in_process
from offboard_fxt.mission.loader import load_mission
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


REAL_SIH_LOG = Path(__file__).resolve().parents[2] / "docs" / "real-sitl" / "px4-v1.16-sih_paper_helix_fxt.csv"


def _real_log_after_takeoff() -> dict[str, np.ndarray]:
    import csv

    with open(REAL_SIH_LOG, encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))
                if r["segment"] not in ("", "takeoff") and r["thrust_norm"] != ""]
    return {k: np.array([float(r[k]) for r in rows]) for k in ("t_s", "thrust_norm", "vz_m_s", "saturated")}


def test_plant_limit_cycle_matches_the_real_px4_sih_log_measured_the_same_way(plan):
    # GIVEN the real PX4 v1.16 SIH flight of this configuration (shipped log) and the plant's
    # in-process flight of the same pinned configuration on sih_quadx
    real = _real_log_after_takeoff()
    real_cyc = limit_cycle(real["t_s"], real["thrust_norm"], real["vz_m_s"])
    out = fly_in_process(plan, disturbance="none", airframe="sih_quadx", seed=1)
    m = _after_takeoff(out)
    sim_cyc = limit_cycle(out["t_s"][m], out["thrust_norm"][m], out["vel_enu_m_s"][m, 2])
    # WHEN both are measured by the same function (Welch, 0.12 Hz bins at 30 Hz / 256)
    # THEN the cycle frequencies agree within 0.3 Hz (between two and three Welch bins; the real
    # log's segments spread 3.05-3.28 Hz), the phase lags within 10 deg (real segments spread
    # 81.6-86.8 deg), and the thrust std within 30 %
    assert abs(sim_cyc["freq_hz"] - real_cyc["freq_hz"]) <= 0.3, (sim_cyc, real_cyc)
    assert abs(sim_cyc["phase_lag_deg"] - real_cyc["phase_lag_deg"]) <= 10.0, (sim_cyc, real_cyc)
    assert abs(sim_cyc["thrust_std"] / real_cyc["thrust_std"] - 1.0) <= 0.3, (sim_cyc, real_cyc)
