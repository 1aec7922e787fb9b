"""The identification's output: the mission vehicle section and the gains of the vehicle rule."""

from __future__ import annotations

import math

import pytest
import yaml

from offboard_fxt.identify.analyze import Identification
from offboard_fxt.identify.fit import Estimate, ResponseFit
from offboard_fxt.identify.report import flight_gains, vehicle_section, write_vehicle_yaml
from offboard_fxt.mission.loader import parse_mission_text


def _ident(hover=0.49, gain=20.0, lag=0.05, tau=0.08, dead=0.1, link=0.002, noise=0.021):
    def fit(params):
        return ResponseFit("m", {k: Estimate(v, 0.001) for k, v in params.items()}, 0.0, 1.0, 100, 0.05)

    return Identification(
        vertical=fit({"hover_thrust": hover, "gain_m_s2": gain, "lag_s": lag, "dead_time_s": 0.02,
                      "drag_1_s": 1.0, "lag_plus_dead_time_s": lag + 0.02}),
        roll=fit({"tau_s": tau, "dead_time_s": dead, "gain": 1.0, "offset_rad": 0.0, "bandwidth_hz": 2.0}),
        pitch=fit({"tau_s": tau, "dead_time_s": dead, "gain": 1.0, "offset_rad": 0.0, "bandwidth_hz": 2.0}),
        link_delay=Estimate(link, 0.0001, "s"), velocity_noise=Estimate(noise, 0.001, "m/s"), source="test")


def test_vehicle_section_holds_the_schema_fields_from_the_fits():
    """GIVEN hover 0.49, gain 20 m/s^2 per unit, lag 50 ms, attitude tau 80 ms + dead 100 ms,
    a 4 ms round trip, on a 1 kg vehicle
    WHEN the vehicle section is made
    THEN thrust_max_n = m (K (1 - h) + g) = 20.01 N, attitude_tau_s = tau + dead - RTT = 0.176 s,
    and only fields the mission schema knows appear."""
    v = vehicle_section(_ident(), mass_kg=1.0, g_m_s2=9.81)
    assert v["hover_thrust"] == 0.49
    assert v["thrust_max_n"] == pytest.approx(1.0 * (20.0 * 0.51 + 9.81), abs=1e-3)
    assert v["attitude_tau_s"] == pytest.approx(0.08 + 0.1 - 0.004, abs=1e-3)
    assert v["thrust_lag_s"] == 0.05 and v["velocity_noise_m_s"] == 0.021
    from offboard_fxt.mission import fields

    assert set(v) <= {f.name for f in fields.VEHICLE}


def test_gains_come_from_the_vehicle_rule():
    """GIVEN the identified vehicle WHEN the gains are made THEN they are exactly
    control.tuning.flight_gains of its lag, its attitude rise time and its velocity noise."""
    from offboard_fxt.control.tuning import flight_gains as rule

    ident = _ident()
    fg = flight_gains(ident)
    ref = rule(0.05, ident.attitude_rise_s, delay_s=0.0, velocity_noise_m_s=0.021)
    assert fg.gains == ref.gains and fg.observer == ref.observer
    assert math.isfinite(fg.theorem6_bound_s) and fg.theorem6_bound_s == ref.theorem6_bound_s


def test_written_sections_load_as_a_mission(tmp_path):
    """GIVEN the identification written to vehicle.yaml WHEN its sections are put into a mission
    with a take-off and a landing THEN the mission loader accepts them unchanged."""
    ident = _ident()
    v = vehicle_section(ident, mass_kg=1.0)
    p = write_vehicle_yaml(tmp_path / "vehicle.yaml", ident, v, flight_gains(ident))
    doc = yaml.safe_load(p.read_text())
    doc["segments"] = [{"type": "takeoff", "height_m": 1.0}, {"type": "land"}]
    m = parse_mission_text(yaml.safe_dump(doc), str(tmp_path / "m.yaml"))
    assert m.vehicle.hover_thrust == 0.49 and m.controller.name == "fxt"
