"""The baselines flown in closed loop on the paper's model (sim.closed_loop, 250 Hz ZOH, RK4 1 ms).

Short runs (4-8 s) with tolerances derived from each controller's linear gains.
"""

from __future__ import annotations

import numpy as np
import pytest

from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.disturbances import DisturbanceTable, make_disturbance
from offboard_fxt.sim.closed_loop import run_closed_loop
from offboard_fxt.types import Reference

M, G = 2.0, 9.8


def hold(p):
    p = np.asarray(p, dtype=float)
    return lambda t: Reference(t, p)


def constant_disturbance(d_xyz, duration_s: float) -> DisturbanceTable:
    n = int(duration_s / 1e-3) + 2
    vals = np.zeros((n, 6))
    vals[:, :3] = d_xyz
    return DisturbanceTable(1e-3, vals)


def _pid_hover_under(d, duration_s=30.0):
    c = make_position_controller("pid", mass_kg=M, g_m_s2=G)
    return run_closed_loop(c, hold([0.0, 0.0, 1.0]), duration_s,
                           disturbance=constant_disturbance(d, duration_s),
                           initial_pos_enu_m=(0.0, 0.0, 1.0))


def test_pid_integrator_removes_a_constant_horizontal_disturbance():
    # GIVEN a hover setpoint and a constant horizontal push of (0.3, -0.2) m/s^2 for 30 s
    r = _pid_hover_under([0.3, -0.2, 0.0])
    # THEN the velocity integrator removes the steady error. Without it the offset would be
    # d/(K_vp K_p) = 0.3/(1.8*0.95) = 0.18 m; the slowest closed-loop pole of the PX4 defaults,
    # root of s^3 + 1.8 s^2 + 2.11 s + 0.38 (D term aside), is -0.21 1/s, so after 30 s
    # exp(-0.21*30) * 0.18 m = 0.3 mm is left
    assert np.all(np.abs(r.err_pos[-1]) < 1e-3), r.err_pos[-1]
    # AND early on the offset was of the P-only size
    assert abs(r.err_pos[int(2.0 / r.dt_s), 0]) > 0.05


def test_pid_tracking_anti_windup_leaks_under_an_upward_push_as_px4_does():
    # GIVEN the same horizontal push plus an upward one of 0.4 m/s^2: the vertical loop then
    # commands a_z = -0.4, and PX4's "produced" horizontal acceleration thr_xy * g / hover
    # equals a_xy (g + a_z)/g < a_xy, which its tracking anti-windup reads as saturation
    d = np.array([0.3, -0.2, 0.4])
    r = _pid_hover_under(d)
    # THEN a steady offset remains where the integrator input v_err = (2/K_vp)(a_sp - a_prod)
    # balances: a_sp,x = -d_x g/(g - d_z), offset = (2/K_vp) (d_z/g) |a_sp,x| / K_p = 1.49 cm
    a_sp = -d[:2] * G / (G - d[2])
    expected = -(2.0 / 1.8) * (d[2] / G) * a_sp / 0.95
    # (tolerance: the slow pole's residual after 30 s, 0.3 mm, as in the test above)
    assert r.err_pos[-1, :2] == pytest.approx(expected, abs=4e-4)
    assert abs(r.err_pos[-1, 2]) < 1e-4  # the vertical integrator is unaffected


def test_pid_flies_a_step_without_overshooting_the_speed_limits():
    # GIVEN a 5 m step east and 2 m up from hover, no disturbance
    c = make_position_controller("pid", mass_kg=M, g_m_s2=G)
    r = run_closed_loop(c, hold([5.0, 0.0, 3.0]), 12.0, initial_pos_enu_m=(0.0, 0.0, 1.0))
    # THEN it arrives within 5 cm in 12 s, and never exceeds MPC_Z_VEL_MAX_UP (3 m/s) or
    # MPC_XY_VEL_MAX (12 m/s) -- the 5 m step asks 0.95*5 = 4.75 m/s, below the limit
    assert np.linalg.norm(r.err_pos[-1]) < 0.05
    assert r.vel[:, 2].max() <= 3.0 + 0.1  # velocity loop overshoot on a 4 m/s^2 P gain
    assert np.abs(r.vel[:, 0]).max() < 4.75 + 0.1


def test_geometric_with_observer_beats_geometric_without_it_under_case_1():
    # GIVEN the paper's spiral under case-1 disturbances (0.5 m/s^2 sinusoids), 8 s
    def rmse(gains):
        c = make_position_controller("geometric", mass_kg=M, g_m_s2=G, gains=gains)
        r = run_closed_loop(c, None, 8.0, disturbance=make_disturbance(1, 8.0))
        e = np.linalg.norm(r.err_pos, axis=1)
        return float(np.sqrt(np.mean(e[r.t >= 5.0] ** 2)))

    plain, with_obs = rmse(None), rmse({"use_observer": True})
    # THEN without the observer the disturbance leaves an error of order |d|/k_x = 0.5/16 = 3 cm
    assert 0.01 < plain < 0.06
    # AND the observer's feed-forward removes most of it (measured about x20; claim > x5)
    assert with_obs < plain / 5


@pytest.mark.parametrize("name", ["pid", "geometric"])
def test_baselines_track_the_spiral_without_disturbance(name):
    # GIVEN the section-13 spiral and initial errors, no disturbance, 8 s
    c = make_position_controller(name, mass_kg=M, g_m_s2=G)
    r = run_closed_loop(c, None, 8.0)
    e = np.linalg.norm(r.err_pos, axis=1)
    rmse = float(np.sqrt(np.mean(e[r.t >= 5.0] ** 2)))
    # THEN the geometric law tracks to below a millimetre (feed-forward + stiff gains) and the
    # PX4 cascade to a few centimetres: its D term acts on the measured acceleration, so the
    # 0.25 m/s^2 centripetal acceleration costs 0.2*0.25/(1.8*0.95) = 3 cm
    bound = {"pid": 0.06, "geometric": 1e-3}[name]
    assert rmse < bound
    assert not r.meta["diverged"]
