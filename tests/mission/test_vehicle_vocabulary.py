"""The mission's vehicle and loop sections are the control core's vocabulary (the names
ControlStep.for_vehicle takes): the same specs, the vehicle's thrust floor, and loop options a
controller cannot use refused at load with the field's line."""

from __future__ import annotations

import dataclasses
import os
import textwrap

import pytest

from offboard_fxt.control.vehicle import LOOP_FIELDS, VEHICLE_FIELDS
from offboard_fxt.errors import ConfigError
from offboard_fxt.mission import fields as F
from offboard_fxt.mission import parse_mission_text
from offboard_fxt.runtime.plan import plan_from_mission

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SEGMENTS = "segments:\n  - {type: takeoff, height_m: 1.0}\n  - {type: hold, duration_s: 1.0}\n"


def _parse(text: str):
    return parse_mission_text(textwrap.dedent(text) + SEGMENTS, "m.yaml", base_dir=ROOT)


def test_mission_vehicle_and_loop_fields_are_the_cores_with_the_missions_defaults():
    core = {s.name: s for s in VEHICLE_FIELDS}
    mission = {s.name: s for s in F.VEHICLE}
    assert set(mission) == set(core) | {"airframe", "file"}
    for name, spec in core.items():
        m = mission[name]
        assert (m.kind, m.unit, m.minimum, m.maximum, m.exclusive_minimum, m.exclusive_maximum) == (
            spec.kind, spec.unit, spec.minimum, spec.maximum, spec.exclusive_minimum,
            spec.exclusive_maximum), name
    assert F.LOOP is LOOP_FIELDS
    assert (mission["mass_kg"].default, mission["g_m_s2"].default) == (2.0, 9.8)
    assert dataclasses.replace(mission["hover_thrust"], default=None, description="") == \
        dataclasses.replace(core["hover_thrust"], description="")


def test_the_vehicles_thrust_floor_is_the_flights_floor():
    """GIVEN thrust_min_n 5.886 N on a 2 kg vehicle hovering at 0.6 THEN the link's normalized
    floor is 5.886 / 19.62 * 0.6 = 0.18, and the controller's guard is the same 5.886 N."""
    plan = plan_from_mission(_parse("vehicle: {mass_kg: 2.0, g_m_s2: 9.81, hover_thrust: 0.6, "
                                    "thrust_min_n: 5.886}\n"))
    assert plan.thrust.thr_min == pytest.approx(0.18)
    assert plan.make_controller().limits.thrust_min_n == pytest.approx(5.886)


def test_a_floor_that_cannot_let_the_vehicle_descend_is_refused_at_load():
    with pytest.raises(ConfigError) as exc:
        _parse("vehicle: {mass_kg: 2.0, g_m_s2: 9.81, hover_thrust: 0.6, thrust_min_n: 20.0}\n")
    msg = str(exc.value)
    assert "line 1" in msg and "vehicle.thrust_min_n" in msg and "19.6 N" in msg


def test_loop_options_for_pid_are_refused_with_the_fields_line_and_the_gate_is_not():
    with pytest.raises(ConfigError) as exc:
        _parse("vehicle: {mass_kg: 2.0, hover_thrust: 0.6}\ncontroller: {name: pid}\n"
               "loop: {takeoff_gate: true, predict: true}\n")
    assert "loop.predict" in str(exc.value) and "line 3" in str(exc.value)
    m = _parse("vehicle: {mass_kg: 2.0, hover_thrust: 0.6}\ncontroller: {name: pid}\n"
               "loop: {takeoff_gate: true}\n")
    plan = plan_from_mission(m)
    assert plan.step.liftoff is not None
    assert plan.make_controller().gains.thr_hover == 0.6  # the vehicle's, not PX4's default 0.5
