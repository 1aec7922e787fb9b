"""Discrete closed loop (any PositionController at a control rate, ZOH) against the
continuous paper simulation, and the record it produces."""

import csv
import math

import numpy as np
import pytest

from offboard_fxt.control.base import Diagnostics
from offboard_fxt.control.config import Limits
from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.control.functions import thrust_map
from offboard_fxt.disturbances import make_disturbance
from offboard_fxt.frames import euler_zyx_to_quat
from offboard_fxt.sim._kernels import NCOL
from offboard_fxt.sim.closed_loop import run_closed_loop, run_continuous
from offboard_fxt.sim.paper import run_paper
from offboard_fxt.sim.scenario import PAPER_REFERENCE
from offboard_fxt.types import AttitudeThrustCommand


@pytest.fixture(scope="module")
def cont_and_1khz():
    return run_paper("fxt", 1), run_paper("fxt", 1, control_rate_hz=1000.0)


def test_discrete_at_1khz_matches_the_continuous_simulation(cont_and_1khz):
    # GIVEN the same scenario in both timing modes, the discrete one holding the position
    # command for one 1 ms plant step (the continuous one re-evaluates it at every RK4 stage)
    c, d = cont_and_1khz
    mc, md = c.metrics(), d.metrics()
    # THEN the trajectories agree within 1 mm (measured 0.47 mm, during the initial transient,
    # where the virtual control reaches ~7 m/s^2 and a 1 ms hold shifts it by ~1 % per step)
    # and the tracking metrics within 5 %
    assert np.max(np.abs(c.pos - d.pos)) < 1e-3
    assert md["settle_time_pos_s"] == pytest.approx(mc["settle_time_pos_s"], abs=0.005)
    assert md["rmse_pos_m"] == pytest.approx(mc["rmse_pos_m"], rel=0.05)
    assert md["max_abs_torque"] == pytest.approx(mc["max_abs_torque"], rel=0.01)
    # AND the smooth FxT torque stays smooth: chattering index within 15 % (1.05 N m/s)
    assert md["chatter_index"] == pytest.approx(mc["chatter_index"], rel=0.15)
    assert md["observer_max_err_after_tp"] == pytest.approx(mc["observer_max_err_after_tp"], rel=0.05)


def test_at_250_hz_tracking_degrades_little_but_the_held_command_raises_chattering():
    c = run_paper("fxt", 1).metrics()
    d = run_paper("fxt", 1, control_rate_hz=250.0).metrics()
    # The 4 ms steps of the desired angles pass the 40 rad/s command filter as ramps of its
    # second derivative: the torque gets steps, so C rises by orders of magnitude, while the
    # position RMSE changes by under 10 %.
    assert d["rmse_pos_m"] == pytest.approx(c["rmse_pos_m"], rel=0.10)
    assert d["chatter_index"] > 20 * c["chatter_index"]
    assert d["settle_time_pos_s"] == pytest.approx(c["settle_time_pos_s"], abs=0.02)


class HoverPD:
    """A plain PD position controller written only against the shared interface."""

    name = "test-pd"

    def __init__(self):
        self._lim = Limits().as_array()
        self._diag = Diagnostics()

    def reset(self, state, ref):
        pass

    @property
    def diagnostics(self):
        return self._diag

    def update(self, t_s, state, ref):
        e = state.pos_enu_m - ref.pos_enu_m
        de = state.vel_enu_m_s - ref.vel_enu_m_s
        u = ref.acc_enu_m_s2 - 4.0 * e - 4.0 * de
        u1, phi, theta, _, _, _, sat = thrust_map(u[0], u[1], u[2], ref.yaw_rad, 2.0, 9.8,
                                                  self._lim)
        self._diag = Diagnostics(e, de, np.zeros(3), np.zeros(3), u)
        return AttitudeThrustCommand(t_s, euler_zyx_to_quat(phi, theta, ref.yaw_rad), u1,
                                     accel_cmd_enu_m_s2=u, saturated=sat)


def test_any_object_of_the_interface_flies_the_paper_model():
    # GIVEN a PD controller that is none of the built-in laws, at 100 Hz, no disturbance
    res = run_closed_loop(HoverPD(), PAPER_REFERENCE, 10.0, control_rate_hz=100.0)
    # THEN it converges to the spiral (the FxT attitude loop is used inside) to within 5 mm:
    # the command filter delays the tilt by about 2/wf = 50 ms, so the 0.25 m/s^2 centripetal
    # acceleration rotating at 0.5 rad/s is missed by ~6e-3 m/s^2, i.e. ~1.6 mm at kp = 4
    assert not res.meta["diverged"]
    assert res.meta["attitude_law"] == "fxt"
    assert np.linalg.norm(res.err_pos[-1]) < 0.005


def test_commands_are_held_between_ticks(cont_and_1khz):
    res = run_closed_loop(make_position_controller("smc", mass_kg=2.0, g_m_s2=9.8),
                          duration_s=0.2, control_rate_hz=50.0)
    # At 50 Hz with a 1 ms plant, the thrust changes only every 20 rows.
    changes = np.nonzero(np.diff(res.thrust))[0] + 1
    assert set(np.diff(changes)) == {20}


def test_record_has_one_row_per_recorded_step_and_a_csv_with_units(tmp_path):
    res = run_closed_loop(make_position_controller("fxt", mass_kg=2.0, g_m_s2=9.8),
                          duration_s=1.0, record_every=10,
                          disturbance=make_disturbance(1, 1.0))
    assert res.data.shape == (100, NCOL)
    assert res.t[1] - res.t[0] == pytest.approx(0.01)
    res.to_csv(tmp_path / "log.csv")
    with open(tmp_path / "log.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["t_s", "x_m", "y_m", "z_m"]
    assert "dhat_x" in rows[0] and "d_psi" in rows[0] and "tau_phi_n_m" in rows[0]
    assert len(rows) == 101 and len(rows[1]) == len(rows[0]) == NCOL


def test_recorded_true_disturbance_is_the_case_table_and_errors_are_against_the_reference():
    table = make_disturbance(1, 2.0)
    res = run_continuous("fxt", disturbance=table, duration_s=2.0)
    np.testing.assert_allclose(res.d, table.values[: len(res.t)], atol=1e-12)
    p, _, _, _ = PAPER_REFERENCE.sample_arrays(res.t)
    np.testing.assert_allclose(res.err_pos, res.pos - p, atol=1e-12)


def test_invalid_commands_are_not_flown():
    class Broken(HoverPD):
        def update(self, t_s, state, ref):
            cmd = super().update(t_s, state, ref)
            if t_s > 0.5:
                return AttitudeThrustCommand(t_s, cmd.q_wxyz, math.nan, valid=False)
            return cmd

    res = run_closed_loop(Broken(), PAPER_REFERENCE, 1.0, control_rate_hz=100.0)
    # Ticks at 0.51 .. 0.99 s (49 of them) are invalid; the last valid command is held and
    # nothing non-finite reaches the plant.
    assert res.meta["invalid_commands"] == 49
    assert np.all(np.isfinite(res.data))


def test_control_rate_must_be_positive():
    with pytest.raises(ValueError, match="control_rate_hz"):
        run_closed_loop(HoverPD(), control_rate_hz=0.0)


def test_a_plain_function_reference_is_recorded_like_the_vectorised_spiral():
    # GIVEN the same spiral as a plain callable (as a mission trajectory is handed in)
    ctrl = make_position_controller("fxt", mass_kg=2.0, g_m_s2=9.8)
    res_fn = run_closed_loop(ctrl, lambda t: PAPER_REFERENCE(t), 0.5)
    ctrl = make_position_controller("fxt", mass_kg=2.0, g_m_s2=9.8)
    res_vec = run_closed_loop(ctrl, PAPER_REFERENCE, 0.5)
    # THEN both record the same reference, errors and states
    np.testing.assert_allclose(res_fn.ref_pos, res_vec.ref_pos, atol=1e-12)
    np.testing.assert_allclose(res_fn.data, res_vec.data, atol=1e-12)


def test_a_controller_without_a_position_observer_reports_no_observer_error_there():
    """GIVEN pid (no position observer; its attitude loop keeps the simulation's FxT observer) on
    case 1 WHEN its metrics are computed THEN the position channels have no observer error (None:
    before, the disturbance itself, 0.5 m/s^2, was reported as the observer's error) and the
    aggregate is the attitude observer's, the same as FxT's attitude channels; the run's
    configuration records no position observer."""
    pid = run_paper("pid", "1", duration_s=6.0, control_rate_hz=250)
    fxt = run_paper("fxt", "1", duration_s=6.0)
    mp, mf = pid.metrics(), fxt.metrics()
    assert pid.meta["configuration"]["observer"] is None
    assert mp["observer_max_err_per_channel"][:3] == [None, None, None]
    assert mp["observer_max_err_after_tp"] == pytest.approx(max(mf["observer_max_err_per_channel"][3:]), rel=1e-6)
    assert mp["observer_max_err_after_tp"] < 0.01
