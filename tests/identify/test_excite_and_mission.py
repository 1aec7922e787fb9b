"""The excitation is bounded and added exactly; the identification mission is short and valid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt import frames
from offboard_fxt.identify.excite import (
    MAX_THRUST_AMPLITUDE,
    MAX_TILT_STEP_DEG,
    MAX_WINDOW_S,
    ExcitationConfig,
    ExcitedController,
    make_schedule,
)
from offboard_fxt.identify.mission import MAX_FLIGHT_S, identification_mission, mission_duration_s
from offboard_fxt.mission.check import raise_on_violation, summarize
from offboard_fxt.mission.loader import parse_mission_text
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

MISSIONS = str(__import__("pathlib").Path(__file__).resolve().parents[2] / "offboard_fxt" / "examples" / "missions")


def test_limits_have_their_stated_values():
    """GIVEN the excitation limits WHEN read THEN 0.10 thrust, 8 deg, 20 s windows, 60 s flight."""
    assert (MAX_THRUST_AMPLITUDE, MAX_TILT_STEP_DEG, MAX_WINDOW_S, MAX_FLIGHT_S) == (0.10, 8.0, 20.0, 60.0)


@pytest.mark.parametrize("kw", [{"thrust_amplitude": 0.1001}, {"thrust_amplitude": 0.0},
                                {"tilt_step_deg": 8.01}, {"roll_s": 20.5}, {"thrust_amplitude": math.nan},
                                {"thrust_dwell_s": (0.5, 0.1)}])
def test_out_of_range_excitation_is_refused(kw):
    """GIVEN an excitation beyond a limit WHEN configured THEN ValueError naming it."""
    with pytest.raises(ValueError):
        ExcitationConfig(**kw)


def test_limit_values_themselves_are_accepted():
    """GIVEN exactly the limits WHEN configured THEN accepted."""
    ExcitationConfig(thrust_amplitude=0.10, tilt_step_deg=8.0, thrust_s=20.0, roll_s=20.0, pitch_s=0.0)


@settings(max_examples=40, deadline=None)
@given(a=st.floats(0.005, 0.1), deg=st.floats(0.5, 8.0), ts=st.floats(0, 20), rs=st.floats(0, 20),
       seed=st.integers(0, 10_000), t=st.floats(-5, 80))
def test_schedule_never_exceeds_its_bounds(a, deg, ts, rs, seed, t):
    """GIVEN any admissible excitation WHEN sampled at any time THEN |thrust| <= a, |roll|, |pitch|
    <= the step, one axis at a time, and nothing outside [0, duration)."""
    cfg = ExcitationConfig(thrust_amplitude=a, tilt_step_deg=deg, thrust_s=ts, roll_s=rs, pitch_s=rs, seed=seed)
    s = make_schedule(cfg)
    assert s.duration_s <= cfg.duration_s + 1e-9
    e = s.at(t)
    assert abs(e.thrust) <= a + 1e-12
    assert max(abs(e.roll_rad), abs(e.pitch_rad)) <= math.radians(deg) + 1e-12
    assert sum(v != 0 for v in (e.thrust, e.roll_rad, e.pitch_rad)) <= 1
    if not 0 <= t < s.duration_s:
        assert (e.thrust, e.roll_rad, e.pitch_rad) == (0.0, 0.0, 0.0)


def test_schedule_windows_come_in_order_and_excite_each_axis():
    """GIVEN the default excitation WHEN drawn THEN thrust, roll, pitch windows follow each other
    and each holds both signs of its step."""
    s = make_schedule(ExcitationConfig())
    w = s.windows_s
    assert w["thrust"][0] == 0.0 and w["thrust"][1] == w["roll"][0] and w["roll"][1] == w["pitch"][0]
    assert {np.sign(v) for v in s.thrust[np.array(s.window) == "thrust"]} == {-1.0, 1.0}
    assert {np.sign(v) for v in s.roll_rad[np.array(s.window) == "roll"]} == {-1.0, 0.0, 1.0}


class _Hover:
    name = "hover"
    diagnostics = None

    def reset(self, state, ref):
        pass

    def update(self, t_s, state, ref):
        return AttitudeThrustCommand(t_s, frames.euler_zyx_to_quat(0.0, 0.0, 0.4), 19.6)


def test_excited_controller_adds_the_scheduled_thrust_and_roll():
    """GIVEN a controller commanding 19.6 N level at yaw 0.4 and a 5 s start
    WHEN updated inside the thrust window and the roll window
    THEN the thrust grows by amplitude * m g / hover exactly and the roll is the step, yaw kept."""
    cfg = ExcitationConfig(thrust_amplitude=0.05, tilt_step_deg=4.0)
    s = make_schedule(cfg)
    c = ExcitedController(_Hover(), s, start_s=5.0, newton_per_unit=2.0 * 9.8 / 0.6)
    st0 = VehicleState(t_s=100.0, pos_enu_m=(0, 0, 1), vel_enu_m_s=(0, 0, 0))
    ref = Reference(t_s=100.0, pos_enu_m=(0, 0, 1))
    c.reset(st0, ref)
    assert c.update(104.9, st0, ref).thrust_n == pytest.approx(19.6)
    cmd = c.update(105.0, st0, ref)
    assert cmd.thrust_n == pytest.approx(19.6 + 0.05 * 2.0 * 9.8 / 0.6)
    t_roll = 105.0 + s.windows_s["roll"][0] + 1e-3
    cmd = c.update(t_roll, st0, ref)
    r, p, y = frames.quat_to_euler_zyx(cmd.q_wxyz)
    assert (r, p, y) == pytest.approx((math.radians(4.0), 0.0, 0.4), abs=1e-9)
    assert cmd.thrust_n == pytest.approx(19.6)


def test_identification_mission_is_valid_and_under_a_minute():
    """GIVEN the default identification mission on x500 WHEN loaded and checked like any mission
    THEN it passes, and take-off + settle + excitation + landing last under 60 s."""
    text = identification_mission({"airframe": "x500"}, height_m=1.5)
    m = parse_mission_text(text, "identify.yaml", base_dir=MISSIONS)
    raise_on_violation(summarize(m))
    assert m.trajectory(0.0).duration_s == pytest.approx(mission_duration_s(1.5, ExcitationConfig()))
    assert m.trajectory(0.0).duration_s < MAX_FLIGHT_S


def test_identification_mission_refuses_a_flight_over_a_minute():
    """GIVEN excitation windows of 3 x 20 s WHEN the mission is generated THEN ValueError."""
    with pytest.raises(ValueError, match="more than 60 s"):
        identification_mission({"airframe": "x500"}, excitation=ExcitationConfig(thrust_s=20, roll_s=20, pitch_s=20))
