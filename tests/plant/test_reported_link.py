"""Over real sockets: sitl-plant sends its airframe's estimate and logs it beside the truth."""

from __future__ import annotations

import csv

import numpy as np
import pytest

pytestmark = pytest.mark.network


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_sih_quadx_streams_its_estimate_and_the_truth_log_has_both(plant_factory, tmp_path):
    # GIVEN sitl-plant flying sih_quadx (reporting model on), at rest on the ground, logging
    plant = plant_factory("--airframe", "sih_quadx", "--log", str(tmp_path), speed=5.0)
    plant.wait_heartbeat()
    msgs = []
    while len(msgs) < 90:  # 3 plant seconds of LOCAL_POSITION_NED
        m = plant.recv("LOCAL_POSITION_NED", 2.0)
        assert m is not None
        msgs.append(m)
    plant.close()
    rows = {round(float(r["t_s"]) * 1000): r for r in _rows(tmp_path / "truth.csv")}
    # WHEN a message and a truth row share a plant time (every 100 ms)
    both = [(m, rows[m.time_boot_ms]) for m in msgs if m.time_boot_ms in rows]
    assert len(both) >= 8
    for m, r in both:
        # THEN the message carries exactly the logged estimate (est_* columns, 5 decimals)...
        assert m.x == pytest.approx(float(r["est_x_ned_m"]), abs=2e-5)
        assert m.vz == pytest.approx(float(r["est_vz_ned_m_s"]), abs=2e-5)
        # ... while the truth beside it is the vehicle at rest at the origin
        assert float(r["x_ned_m"]) == 0.0 and float(r["vz_ned_m_s"]) == 0.0
    # and the estimate is not the truth: it wanders (stated std 0.25 m) and is noisy
    xs = np.array([m.x for m in msgs])
    vzs = np.array([m.vz for m in msgs])
    assert np.all(xs != 0.0) and np.std(vzs) > 0.005


def test_estimate_overrides_on_the_command_line_turn_the_model_off(plant_factory, tmp_path):
    # GIVEN sih_quadx with --estimate-noise 0 --estimate-delay-ms 0 WHEN at rest THEN what is
    # reported is the truth again (0 exactly), and the log's est_* columns say the same
    plant = plant_factory("--airframe", "sih_quadx", "--estimate-noise", "0", "--estimate-delay-ms", "0",
                          "--log", str(tmp_path), speed=5.0)
    plant.wait_heartbeat()
    for _ in range(10):
        m = plant.recv("LOCAL_POSITION_NED", 2.0)
        assert (m.x, m.y, m.z, m.vx, m.vy, m.vz) == (0.0,) * 6
    plant.close()
    r = _rows(tmp_path / "truth.csv")[-1]
    assert float(r["est_x_ned_m"]) == 0.0 and float(r["est_vz_ned_m_s"]) == 0.0
