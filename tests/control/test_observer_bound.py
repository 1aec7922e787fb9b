"""A hover thrust the observer cannot absorb is reported, not silent: the step says its estimate
sits at its clip, the flight summary counts those ticks and fly/demo print one warning line."""

import dataclasses

import numpy as np
import pytest

from offboard_fxt import ControlStep, Reference, VehicleState
from offboard_fxt.runtime.cli import observer_warning
from offboard_fxt.runtime.recorder import FlightRecorder

TRUE_HOVER = 0.6


def _hover_flight(hover_thrust: float, seconds: float = 6.0, observer=None, per_tick=None):
    """Hold (0, 0, 1) m with a step that believes ``hover_thrust``, on a point mass whose real
    hover thrust is 0.6 (thrust axis as commanded, one 50 Hz tick late); ``per_tick(step, out)``
    sees every tick."""
    step = ControlStep.for_vehicle("fxt", mass_kg=2.0, hover_thrust=hover_thrust,
                                   velocity_noise_m_s=0.0, observer=observer)
    dt, p, v, q = 0.02, np.array([0.0, 0.0, 1.0]), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    flags = []
    for k in range(int(seconds / dt)):
        out = step.update(VehicleState(k * dt, p, v, q), Reference(k * dt, (0.0, 0.0, 1.0)))
        flags.append(step.observer_at_bound()[0][2])
        if per_tick is not None:
            per_tick(step, out)
        acc = out.thrust_norm / TRUE_HOVER * 9.81 * out.thrust_axis_enu() - (0.0, 0.0, 9.81)
        v = v + acc * dt
        p, q = p + v * dt, out.q_wxyz
    return np.array(flags), p, step


def test_a_hover_thrust_twice_too_low_holds_the_vertical_estimate_at_its_clip():
    """GIVEN a step told hover thrust 0.3 on a vehicle that needs 0.6 (it delivers half the
    thrust it is asked for: a disturbance of -g/2, beyond the 0.4 g clip) THEN after the first
    second the vertical estimate sits at its clip on every tick and the height stays off."""
    flags, p, step = _hover_flight(0.3)
    assert flags[50:].all()
    est, _ = step.observer_at_bound()
    assert not est[0] and not est[1]
    assert step.controller.observer.dhat[2] == pytest.approx(-0.4 * 9.81, rel=1e-3)
    assert abs(p[2] - 1.0) > 0.01


def test_a_right_hover_thrust_leaves_the_observer_inside_its_bounds():
    flags, p, _ = _hover_flight(TRUE_HOVER)
    assert not flags.any()
    assert abs(p[2] - 1.0) < 0.005


def _output_and_axes(seen):
    """A ``per_tick`` that records the output's flag and the step's per-axis bounds."""
    def record(step, out):
        est, gain = step.observer_at_bound()
        seen.append((out.observer_at_bound, bool(est.any()), bool(gain.any())))
    return record


def test_each_output_says_whether_the_observer_sits_at_a_bound_on_some_axis():
    """GIVEN a hover thrust twice too low, once with the estimate's clip and once without it
    (then only the adaptive gain reaches its bound, k_max), and a right hover thrust WHEN every
    tick's output is read THEN its observer_at_bound is the step's per-axis bounds on any axis,
    estimate or gain: True on most ticks of the bad flights (each bound alone raises it), never
    in the good one."""
    clipped: list = []
    _hover_flight(0.3, observer=None, per_tick=_output_and_axes(clipped))
    params = ControlStep.for_vehicle("fxt", mass_kg=2.0, hover_thrust=0.3,
                                     velocity_noise_m_s=0.0).controller.observer.params
    assert params.dhat_max_m_s2 is not None and params.k_max is not None
    unclipped: list = []
    _hover_flight(0.3, observer=dataclasses.replace(params, dhat_max_m_s2=None),
                  per_tick=_output_and_axes(unclipped))
    right: list = []
    _hover_flight(TRUE_HOVER, per_tick=_output_and_axes(right))
    for seen in (clipped, unclipped, right):
        assert all(flag == (est or gain) for flag, est, gain in seen)
    assert sum(f for f, _, _ in clipped[50:]) == len(clipped) - 50
    assert not any(est for _, est, _ in unclipped)
    assert sum(f for f, _, _ in unclipped) > 0.9 * len(unclipped)
    assert not any(f for f, _, _ in right)


def test_a_step_without_an_observer_never_reports_one_at_a_bound():
    step = ControlStep.for_vehicle("pid", mass_kg=2.0, hover_thrust=0.3)
    s = VehicleState(0.0, (0.0, 0.0, 1.0), (0.0, 0.0, -3.0))
    out = step.update(s, Reference(0.0, (0.0, 0.0, 1.0)))
    assert out.valid and out.observer_at_bound is False
    est, gain = step.observer_at_bound()
    assert not est.any() and not gain.any()


def test_the_summary_counts_the_ticks_and_the_cli_warns_in_one_line():
    rec = FlightRecorder(0.1)
    for k in range(100):
        rec.step(0.02 * k, 0.0, "mission", 0.5, "hold", 0.0)
        rec.observer(np.array([False, False, k >= 20]), np.array([False, False, False]))
    m = rec.measurements(0.3)
    assert m["observer"] == {"ticks": 100, "at_bound_ticks": 80, "z_estimate_at_clip_ticks": 80}
    line = observer_warning({**m, "observer": m["observer"]})
    assert line is not None and "\n" not in line and "80 %" in line and "--hover-thrust" in line
    m["observer"]["z_estimate_at_clip_ticks"] = 10
    assert observer_warning(m) is None
