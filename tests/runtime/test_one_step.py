"""The MAVLink flight, the in-process flight and the discrete simulator run the same ControlStep:
what each sends is exactly what ControlStep gives for the inputs it saw."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.control.step import ControlStep
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.flightlog import read_log
from offboard_fxt.runtime.plan import plan_from_mission

MISSIONS = Path(__file__).parent / "missions"


class _Recorder:
    """Wraps ControlStep.reset/update for the duration of a test, recording inputs and outputs."""

    def __init__(self, monkeypatch):
        self.calls: list[tuple] = []
        self.resets: list[tuple] = []
        orig, orig_reset = ControlStep.update, ControlStep.reset
        rec, resets = self.calls, self.resets

        def update(step, state, ref, **kw):
            out = orig(step, state, ref, **kw)
            rec.append((step, state, ref, kw, out))
            return out

        def reset(step, state, ref, **kw):
            resets.append((step, state, ref, kw))
            return orig_reset(step, state, ref, **kw)

        monkeypatch.setattr(ControlStep, "update", update)
        monkeypatch.setattr(ControlStep, "reset", reset)
        self._orig, self._orig_reset = orig, orig_reset

    def replay(self, make_step) -> None:
        """Feed the recorded reset and inputs to a fresh step: every output must be identical."""
        assert self.calls, "the runtime never called ControlStep.update"
        used = self.calls[0][0]
        assert all(c[0] is used for c in self.calls), "one step object per flight"
        fresh = make_step()
        (_, s0, r0, kw0), = [r for r in self.resets if r[0] is used]
        self._orig_reset(fresh, s0, r0, **kw0)
        for _, state, ref, kw, out in self.calls:
            again = self._orig(fresh, state, ref, **kw)
            assert np.array_equal(again.q_wxyz, out.q_wxyz)
            assert again.thrust_n == out.thrust_n and again.thrust_norm == out.thrust_norm
            assert again.saturated == out.saturated


def _plan():
    return plan_from_mission(load_mission(str(MISSIONS / "hop.yaml")))


def test_in_process_flight_sends_exactly_what_control_step_computes(monkeypatch):
    """GIVEN the hop mission in-process on the x500 plant
    WHEN it flies THEN every setpoint the plant receives is the normalized thrust and attitude
    of a ControlStep.update until the touchdown, then a level attitude at the touchdown thrust
    while the autopilot lands (between an impact and its confirmation: level on the last
    step's thrust), and a fresh step fed the same inputs gives the same outputs."""
    from offboard_fxt import frames
    from offboard_fxt.flights.mission import fly_in_process
    from sitl_plant.vehicle import SimVehicle

    rec = _Recorder(monkeypatch)
    sent: list[tuple] = []
    orig_set = SimVehicle.set_attitude_target

    def set_target(self, q, thrust, *a, **kw):
        sent.append((np.array(q, dtype=float), float(thrust)))
        return orig_set(self, q, thrust, *a, **kw)

    monkeypatch.setattr(SimVehicle, "set_attitude_target", set_target)
    plan = _plan()
    res = fly_in_process(plan, disturbance="none")
    assert res["n"] > 0
    assert np.isfinite(res["t_touchdown_s"])
    flown, after = sent[:len(rec.calls)], sent[len(rec.calls):]
    for (q_ned, u), (*_, out) in zip(flown, rec.calls, strict=True):
        assert u == out.thrust_norm
        assert np.array_equal(q_ned, frames.q_enu_flu_to_ned_frd(out.q_wxyz))
    assert after, "no idle setpoint after the touchdown"
    last_step_thrust = rec.calls[-1][-1].thrust_norm
    for q_ned, u in after:
        roll, pitch, _ = frames.quat_to_euler_zyx(q_ned)
        assert u in (plan.runtime.touchdown_thrust, last_step_thrust) and abs(roll) < 1e-12 and abs(pitch) < 1e-12
    assert after[-1][1] == plan.runtime.touchdown_thrust == 0.05
    rec.replay(plan.make_step)


def test_discrete_simulator_holds_exactly_what_control_step_computes(monkeypatch):
    """GIVEN the paper scenario in discrete mode at 250 Hz for 0.4 s
    WHEN it runs THEN it called ControlStep.update once per tick, and the recorded thrust is
    the step's output of each tick (zero-order hold)."""
    from offboard_fxt.sim.paper import run_paper

    rec = _Recorder(monkeypatch)
    res = run_paper("fxt", 1, duration_s=0.4, control_rate_hz=250.0)
    assert len(rec.calls) == 100
    # row k * 4 is the first plant step of tick k: it holds that tick's thrust
    thrust = res.thrust[::4]
    outs = [c[-1].thrust_n for c in rec.calls]
    assert np.array_equal(thrust, np.asarray(outs[: thrust.size]))


@pytest.mark.network
@pytest.mark.timeout(180)
def test_mavlink_flight_sends_exactly_what_control_step_computes(monkeypatch, fly_plant, tmp_path):
    """GIVEN the hop mission over loopback UDP against the plant at x5
    WHEN it flies THEN every logged tick's normalized thrust is the one a ControlStep.update
    returned for that tick's state, and replaying the inputs on a fresh step reproduces them."""
    rec = _Recorder(monkeypatch)
    summary, err = fly_plant("hop.yaml")
    assert err is None, err
    # the summary reports the take-off's own figures beside the tracking after it
    to = summary["takeoff"]
    assert to["n"] > 0 and 0.0 <= to["overshoot_m"] < 0.5 and 0.0 < to["rmse_m"] <= to["peak_m"]
    _, cols = read_log(tmp_path / "log")
    logged = cols["thrust_norm"][np.isfinite(cols["thrust_norm"])]
    outs = np.array([c[-1].thrust_norm for c in rec.calls])
    assert logged.size == outs.size > 0
    np.testing.assert_allclose(logged, outs, rtol=1e-9)  # the CSV keeps 10 significant digits
    rec.replay(_plan().make_step)
