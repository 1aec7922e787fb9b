"""Each shipped mission flown in the pure simulation (paper's model, no MAVLink)."""

from __future__ import annotations

import glob
import math
import os

import numpy as np
import pytest

from offboard_fxt.control.config import Limits
from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.disturbances import make_disturbance
from offboard_fxt.mission import load_mission
from offboard_fxt.model import QuadParams
from offboard_fxt.sim.closed_loop import run_closed_loop

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MISSIONS = sorted(
    glob.glob(os.path.join(ROOT, "missions", "*.yaml"))
    + glob.glob(os.path.join(ROOT, "missions", "*.plan"))
)


@pytest.mark.parametrize("path", MISSIONS, ids=[os.path.basename(p) for p in MISSIONS])
def test_each_example_mission_is_tracked_within_the_2cm_band_under_case1_disturbance(path):
    # GIVEN the mission's controller, gains, observer, airframe mass and tilt/thrust limits, on
    # the paper's model with the case-1 disturbance (control-law.md eq (75)), 50 Hz control (a typical offboard rate)
    m = load_mission(path, warn=[].append)
    traj = m.trajectory()
    quad = QuadParams(mass_kg=m.vehicle.mass_kg, g_m_s2=m.vehicle.g_m_s2)
    limits = Limits(max_tilt_rad=math.radians(m.max_tilt_deg), thrust_max_n=m.vehicle.thrust_max_n)
    ctrl = make_position_controller(
        m.controller.name,
        mass_kg=m.vehicle.mass_kg,
        g_m_s2=m.vehicle.g_m_s2,
        gains=m.controller.gains,
        observer=m.observer,
        limits=limits,
    )
    dist = make_disturbance(1, traj.duration_s + 1.0, 1, 1e-3)
    # WHEN flown from rest at the arming position (the origin of every mission)
    r = run_closed_loop(
        ctrl,
        traj.sample,
        traj.duration_s,
        quad=quad,
        disturbance=dist,
        initial_pos_enu_m=(0.0, 0.0, 0.0),
        initial_euler_rad=(0.0, 0.0, 0.0),
        control_rate_hz=50.0,
        record_every=20,
    )
    err = np.linalg.norm(r.pos - r.ref_pos, axis=1)
    # THEN the vehicle, starting on the reference, never leaves the 2 cm settling band of
    # control-law.md section 14: the references are smooth (continuous p, v, a), the observer
    # removes the 0.5 m/s^2 disturbance within Tp = 2 s, and the paths need < 8 deg of tilt,
    # far from the 35 deg guard. Measured at 50 Hz: 2.9 mm at worst, < 2.2 mm after 5 s.
    assert np.isfinite(err).all()
    assert err.max() < 0.02, err.max()
    assert r.t[-1] == pytest.approx(traj.duration_s, abs=0.02)
