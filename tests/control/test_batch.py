"""The batched control step gives ControlStep's setpoints for the same inputs.

GIVEN the states and references of a real closed-loop flight (the plant's SIH-like vehicle with
its estimate's noise and delay, case-1 disturbance, a spiral with a 0.87 m initial error: the
laws' surfaces, observers, saturations and motor-lag bookkeeping all move), WHEN every study
controller's ``ControlStep`` and one ``BatchStep`` holding the same controllers are fed the same
inputs tick by tick (with a 15 m jump of the reference in the middle so every guard acts),
THEN the attitude and thrust they send agree to 1e-9 (the tolerance of the
issue; the two paths run the same kernels and the same bookkeeping in the same order, so in
practice they agree bit for bit), and so do the saturation and validity flags.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from offboard_fxt import frames
from offboard_fxt.control.batch import BatchStep, euler_to_quat, rotmat_to_quat
from offboard_fxt.flights.single import fly_single, study_plant, study_step
from offboard_fxt.sim.scenario import PAPER_REFERENCE
from offboard_fxt.study.grid import Flight, StudyVehicle
from offboard_fxt.study.tuning import STUDY_CONTROLLERS
from offboard_fxt.types import VehicleState

TOL = 1e-9


@pytest.fixture(scope="module")
def recorded_inputs():
    """States a study flight of fxt saw (6 s at 100 Hz), rebuilt from the plant's reports."""
    f = Flight("fxt", StudyVehicle(), seed=2, duration_s=6.0)
    veh = study_plant(f)
    af = veh.airframe
    step = study_step(f, af)
    states = []
    for _ in range(600):
        s = veh.reported
        st = VehicleState(t_s=s.t_s, pos_enu_m=frames.ned_to_enu(s.pos_ned_m),
                          vel_enu_m_s=frames.ned_to_enu(s.vel_ned_m_s),
                          q_wxyz=frames.q_ned_frd_to_enu_flu(s.q_wxyz),
                          omega_flu_rad_s=frames.frd_to_flu(s.omega_frd_rad_s))
        out = step.update(st, PAPER_REFERENCE(s.t_s))
        veh.set_attitude_target(frames.q_enu_flu_to_ned_frd(out.q_wxyz), out.thrust_norm)
        states.append(st)
        veh.step(0.01)
    return af, states


@pytest.mark.parametrize("vehicle", [StudyVehicle(), StudyVehicle(lag_s=0.1, att=0.5, noise_m_s=0.0, tw=1.5)])
def test_batch_step_gives_control_step_setpoints_for_every_study_controller(recorded_inputs, vehicle):
    af, states = recorded_inputs
    names = list(STUDY_CONTROLLERS)
    singles = [study_step(Flight(c, vehicle), af) for c in names]
    batch = BatchStep([study_step(Flight(c, vehicle), af) for c in names])
    worst_q = worst_u = 0.0
    sat_seen = np.zeros(len(names), dtype=bool)
    for k, st in enumerate(states):
        ref = PAPER_REFERENCE(st.t_s)
        if 300 <= k < 420:
            # a 15 m jump of the reference for 1.2 s: the tilt and thrust guards act, the observer
            # freezes its adaptation, the thrust model clamps
            ref = dataclasses.replace(ref, pos_enu_m=ref.pos_enu_m + np.array([12.0, -9.0, 4.0]))
        outs = [s.update(st, ref) for s in singles]
        n = len(names)
        batch.update(np.full(n, st.t_s), np.tile(st.pos_enu_m, (n, 1)), np.tile(st.vel_enu_m_s, (n, 1)),
                     np.tile(st.q_wxyz, (n, 1)), np.tile(ref.pos_enu_m, (n, 1)),
                     np.tile(ref.vel_enu_m_s, (n, 1)), np.tile(ref.acc_enu_m_s2, (n, 1)),
                     np.full(n, ref.yaw_rad))
        for i, o in enumerate(outs):
            assert batch.valid[i] == o.valid, names[i]
            assert batch.saturated[i] == o.saturated, names[i]
            sat_seen[i] |= o.saturated
            worst_q = max(worst_q, float(np.max(np.abs(batch.q_wxyz[i] - o.q_wxyz))))
            worst_u = max(worst_u, abs(batch.thrust_norm[i] - o.thrust_norm),
                          abs(batch.thrust_n[i] - o.thrust_n) / o.thrust_n)
    assert sat_seen.all()
    assert worst_q <= TOL
    assert worst_u <= TOL


def test_quaternion_helpers_are_the_frames_functions_bit_for_bit():
    rng = np.random.default_rng(5)
    q = np.empty(4)
    for _ in range(2000):
        r, p, y = rng.uniform(-3.0, 3.0, 3)
        euler_to_quat(r, p, y, q)
        ref = frames.euler_zyx_to_quat(r, p, y)
        assert np.array_equal(q, ref)
        R = frames.quat_to_rotmat(frames.quat_normalize(rng.standard_normal(4)))
        rotmat_to_quat(R, q)
        assert np.array_equal(q, frames.rotmat_to_quat(R))


def test_batch_step_refuses_what_it_does_not_implement():
    from offboard_fxt.control.step import ControlStep, LiftOffGate, StepConfig

    with pytest.raises(ValueError, match="lift-off"):
        BatchStep([ControlStep.for_vehicle("fxt", mass_kg=1.0, hover_thrust=0.5,
                                           config=StepConfig(liftoff=LiftOffGate()),
                                           thrust_lag_s=0.05, loop={"thrust_lag": True})])
    from offboard_fxt.control.step import LandingApproach

    with pytest.raises(ValueError, match="landing approach"):
        BatchStep([ControlStep.for_vehicle("fxt", mass_kg=1.0, hover_thrust=0.5,
                                           config=StepConfig(landing=LandingApproach()),
                                           thrust_lag_s=0.05, loop={"thrust_lag": True})])
    with pytest.raises(ValueError, match="sliding-mode"):
        BatchStep([ControlStep.for_vehicle("fxt", mass_kg=1.0, hover_thrust=0.5,
                                           config=StepConfig(), thrust_lag_s=0.05,
                                           loop={"thrust_lag": True, "predict": True})])
    with pytest.raises(ValueError, match="sliding-mode"):
        BatchStep([ControlStep.for_vehicle("smc", mass_kg=1.0, hover_thrust=0.5, config=StepConfig(),
                                           thrust_lag_s=0.05, attitude_tau_s=0.175,
                                           loop={"thrust_lag": True, "feedforward_lead": True})])


def test_fly_single_records_the_study_columns():
    log = fly_single(Flight("smc-tanh", StudyVehicle(disturbance="none"), duration_s=1.0))
    assert log["t_s"].shape == (100,)
    assert log["err_enu_m"].shape == (100, 3)
    # the hover start: 0.87 m from the spiral's start, as the paper's initial error
    assert np.linalg.norm(log["err_enu_m"][0]) == pytest.approx(np.sqrt(0.75), abs=1e-6)
