"""The same mission, same controller and same plant model, in-process: no sockets, no clock.

The reference for "how much does MAVLink cost": states are sampled at the telemetry rate the
plant streams (LOCAL_POSITION_NED, 30 Hz), converted with the same frames functions, and each
setpoint reaches the plant's inner loop at once. The states are what the plant reports (its
airframe's estimate: noise, wander, delay; the truth for an airframe without one). The plant (``sitl_plant.vehicle.SimVehicle``) is
imported only when this runs.
"""

from __future__ import annotations

import numpy as np

from offboard_fxt import frames
from offboard_fxt.link.setpoint import encode_attitude_target
from offboard_fxt.runtime.flight import FlightPlan
from offboard_fxt.runtime.flightlog import tracking_metrics
from offboard_fxt.runtime.supervisor import Supervisor
from offboard_fxt.types import Reference, VehicleState


def fly_in_process(plan: FlightPlan, *, disturbance: str = "case1", seed: int = 1,
                   state_rate_hz: float = 30.0, airframe: str | None = None,
                   delay_s: float = 0.0, estimate=None) -> dict:
    """Fly ``plan`` on an in-process SimVehicle and return the tracking metrics.

    Parameters
    ----------
    plan : FlightPlan
        Mission plan (controller, trajectory, thrust model, limits).
    disturbance : str
        Plant disturbance (``none``, ``case1``, ``case2``, ``wind:...``).
    seed : int
        Disturbance seed.
    state_rate_hz : float
        Rate of state samples and controller updates [Hz] (the plant's position stream rate).
    airframe : str, optional
        Plant airframe (default x500).
    delay_s : float
        Transport delay of every setpoint [s] (rounded to whole state periods), to see what a
        given link delay costs.
    estimate : sitl_plant.airframe.ReportingModel, optional
        What the plant reports (default: the airframe's own reporting model).

    Returns
    -------
    dict
        :func:`~offboard_fxt.runtime.flightlog.tracking_metrics` after takeoff, plus per-tick
        arrays ``t_s``, ``err_m``, ``thrust_norm`` (sent), ``saturated``, ``segment`` (kind) and
        ``vel_enu_m_s`` (the velocity the controller saw).
    """
    from sitl_plant.vehicle import SimVehicle

    veh = SimVehicle(airframe, disturbance=disturbance, seed=seed, estimate=estimate)
    veh.arm()
    sup = Supervisor(plan.safety)
    st0 = veh.reported
    origin = frames.ned_to_enu(st0.pos_ned_m)
    q0 = frames.q_ned_frd_to_enu_flu(st0.q_wxyz)
    traj = plan.make_trajectory(frames.quat_to_euler_zyx(q0)[2])
    ctrl = plan.make_controller()
    t0 = st0.t_s
    dt = 1.0 / state_rate_hz
    ts, es, kinds, thr, sat, vel = [], [], [], [], [], []
    first = True
    lag = max(0, int(round(delay_s * state_rate_hz)))
    queue: list = []
    while True:
        s = veh.reported
        state = VehicleState(
            t_s=s.t_s,
            pos_enu_m=frames.ned_to_enu(s.pos_ned_m),
            vel_enu_m_s=frames.ned_to_enu(s.vel_ned_m_s),
            q_wxyz=frames.q_ned_frd_to_enu_flu(s.q_wxyz),
            omega_flu_rad_s=frames.frd_to_flu(s.omega_frd_rad_s),
        )
        tt = s.t_s - t0
        if tt >= traj.duration_s:
            break
        r = traj.sample(tt)
        ref = Reference(t_s=s.t_s, pos_enu_m=np.asarray(r.pos_enu_m) + origin,
                        vel_enu_m_s=r.vel_enu_m_s, acc_enu_m_s2=r.acc_enu_m_s2, yaw_rad=r.yaw_rad,
                        yaw_rate_rad_s=r.yaw_rate_rad_s, yaw_acc_rad_s2=r.yaw_acc_rad_s2,
                        jerk_enu_m_s3=r.jerk_enu_m_s3)
        if first:
            ctrl.reset(state, ref)
            first = False
        cmd = sup.saturate(ctrl.update(s.t_s, state, ref))
        sp = encode_attitude_target(cmd, plan.thrust, rate_feedforward=plan.runtime.rate_feedforward)
        queue.append(sp)
        if len(queue) > lag:
            out = queue.pop(0)
            veh.set_attitude_target(out.q_wxyz_ned_frd, out.thrust_norm)
        ts.append(s.t_s)
        es.append(float(np.linalg.norm(state.pos_enu_m - ref.pos_enu_m)))
        kinds.append(traj.segment_at(tt)[1])
        thr.append(sp.thrust_norm)
        sat.append(bool(cmd.saturated or sp.saturated))
        vel.append(state.vel_enu_m_s)
        veh.step(dt)
    t = np.asarray(ts)
    e = np.asarray(es)
    k = np.asarray(kinds, dtype=object)
    mask = np.zeros(t.size, dtype=bool)
    idx = np.nonzero(k == "takeoff")[0]
    mask[(idx[-1] + 1 if idx.size else 0):] = True
    out = tracking_metrics(t, e, mask, plan.runtime.settle_band_m)
    out.update(t_s=t, err_m=e, thrust_norm=np.asarray(thr), saturated=np.asarray(sat),
               segment=k, vel_enu_m_s=np.asarray(vel))
    return out
