"""ControlStep.from_vehicle and ControlStep.for_vehicle with the vehicle's data build the step the
MAVLink runtime flies: the same inputs give bit-identical setpoints."""

from pathlib import Path

import numpy as np
import pytest

from offboard_fxt import ControlStep, Reference, VehicleState
from offboard_fxt.errors import ConfigError
from offboard_fxt.frames import euler_zyx_to_quat
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.mission.vehicles import bundled_vehicle, read_vehicle_file
from offboard_fxt.runtime.plan import plan_from_mission

ROOT = Path(__file__).resolve().parents[2]
MISSION = str(ROOT / "missions" / "paper_helix.yaml")
RATE_HZ = 50.0


def _inputs(step: ControlStep, mission, n: int = 400):
    """Inputs of a closed loop flown by ``step``: a point mass whose thrust axis follows the
    command with a 0.1 s lag, the reference of the mission's path, a 20-40 ms jittered delay, and
    a ground phase (not lifted off) for the first 0.5 s."""
    traj = mission.trajectory()
    rng = np.random.default_rng(7)
    p, v, axis = np.array([0.0, 0.0, 0.05]), np.zeros(3), np.array([0.0, 0.0, 1.0])
    dt, g = 1.0 / RATE_HZ, mission.vehicle.g_m_s2
    out = []
    for k in range(n):
        t = k * dt
        tilt = np.arctan2(np.hypot(axis[0], axis[1]), axis[2])
        az = np.arctan2(axis[1], axis[0])
        q = euler_zyx_to_quat(-tilt * np.sin(az), tilt * np.cos(az), 0.3)
        st = VehicleState(t, p.copy(), v + rng.normal(0, 0.01, 3), q)
        lifted = k >= 25
        delay = 0.02 + 0.02 * rng.random()
        tt = step.reference_time_s(t, lifted) + (delay if step.predicts else 0.0)
        r = traj.sample(tt)
        ref = Reference(t, r.pos_enu_m, r.vel_enu_m_s, r.acc_enu_m_s2, r.yaw_rad,
                        r.yaw_rate_rad_s, r.yaw_acc_rad_s2, r.jerk_enu_m_s3)
        if k == 0:
            step.reset(st, ref, lifted_off=lifted)
        o = step.update(st, ref, delay_s=delay, lifted_off=lifted)
        out.append((st, ref, delay, lifted, o))
        a_cmd = o.thrust_n / mission.vehicle.mass_kg * o.thrust_axis_enu()
        axis = axis + (o.thrust_axis_enu() - axis) * dt / 0.1
        acc = np.linalg.norm(a_cmd) * axis / np.linalg.norm(axis) - (0.0, 0.0, g) + (0.3, 0.0, 0.0)
        v = v + acc * dt
        p = p + v * dt
        if p[2] < 0.0:
            p[2], v[2] = 0.0, max(0.0, v[2])
    return out


def _replay(step: ControlStep, inputs):
    rows = []
    for k, (st, ref, delay, lifted, _) in enumerate(inputs):
        if k == 0:
            step.reset(st, ref, lifted_off=lifted)
        o = step.update(st, ref, delay_s=delay, lifted_off=lifted)
        rows.append(np.r_[o.q_wxyz, o.thrust_n, o.thrust_norm, o.diagnostics.dhat,
                          o.diagnostics.khat, o.diagnostics.u, float(o.lifted_off)])
    return np.array(rows)


@pytest.fixture(scope="module")
def recorded():
    mission = load_mission(MISSION, vehicle="sih_quadx")
    runtime_step = plan_from_mission(mission).make_step()  # what the MAVLink runtime flies
    inputs = _inputs(runtime_step, mission)
    expected = np.array([np.r_[o.q_wxyz, o.thrust_n, o.thrust_norm, o.diagnostics.dhat,
                               o.diagnostics.khat, o.diagnostics.u, float(o.lifted_off)]
                         for *_, o in inputs])
    assert np.all(np.isfinite(expected))
    assert expected[:, 5].max() > expected[:, 5].min()  # the thrust moved: the loop did something
    return inputs, expected


def _sih_data():
    data = read_vehicle_file(bundled_vehicle("sih_quadx"))
    assert "thrust_max_n" not in data  # the file's ceiling is the linear model's, m g / hover
    return data


@pytest.mark.parametrize("build", [
    pytest.param(lambda: ControlStep.from_vehicle("sih_quadx", mission=MISSION), id="from_vehicle+mission"),
    pytest.param(lambda: ControlStep.from_vehicle("sih_quadx"), id="from_vehicle"),
    pytest.param(lambda: ControlStep.from_vehicle(bundled_vehicle("sih_quadx")), id="from_vehicle-file"),
    pytest.param(lambda: ControlStep.for_vehicle("fxt", **_sih_data()), id="for_vehicle"),
])
def test_same_inputs_give_the_runtimes_setpoints_bit_for_bit(recorded, build):
    """GIVEN the inputs (states, references, delays, lift-off) a closed loop fed to the MAVLink
    runtime's step for paper_helix on sih_quadx (its ground phase included) WHEN they are replayed
    into a step built another way THEN every setpoint and diagnostic is identical."""
    inputs, expected = recorded
    got = _replay(build(), inputs)
    np.testing.assert_array_equal(got, expected)


def test_from_vehicle_names_a_missing_vehicle_in_one_line():
    with pytest.raises(ConfigError) as exc:
        ControlStep.from_vehicle("x5000")
    assert "\n" not in str(exc.value) and "x5000" in str(exc.value)


def test_from_vehicle_honours_a_hover_thrust_override():
    step = ControlStep.from_vehicle("x500", hover_thrust=0.55)
    assert step.thrust.hover_thrust == 0.55
    assert step.thrust.thr_min == pytest.approx(0.2 * 0.55)
