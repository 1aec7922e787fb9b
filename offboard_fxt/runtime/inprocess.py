"""The same mission, same controller and same plant model, in-process: no sockets, no clock.

The reference for "how much does MAVLink cost": states are sampled at the telemetry rate the
plant streams (LOCAL_POSITION_NED, 30 Hz), converted with the same frames functions, and each
setpoint reaches the plant's inner loop at once. The states are what the plant reports (its
airframe's estimate: noise, wander, delay; the truth for an airframe without one). The plant
(``sitl_plant.vehicle.SimVehicle``) is imported only when this runs.
"""

from __future__ import annotations

import numpy as np

from offboard_fxt import frames
from offboard_fxt.errors import FlightError
from offboard_fxt.link.setpoint import encode_step_output
from offboard_fxt.runtime.flight import FlightPlan
from offboard_fxt.runtime.flightlog import takeoff_metrics, tracking_metrics
from offboard_fxt.runtime.supervisor import Supervisor
from offboard_fxt.types import Reference, VehicleState


def _ref(traj, tt: float, t_s: float, origin) -> Reference:
    r = traj.sample(tt)
    return Reference(t_s=t_s, pos_enu_m=np.asarray(r.pos_enu_m) + origin, vel_enu_m_s=r.vel_enu_m_s,
                     acc_enu_m_s2=r.acc_enu_m_s2, yaw_rad=r.yaw_rad, yaw_rate_rad_s=r.yaw_rate_rad_s,
                     yaw_acc_rad_s2=r.yaw_acc_rad_s2, jerk_enu_m_s3=r.jerk_enu_m_s3)


def fly_in_process(plan: FlightPlan, *, disturbance: str = "case1", seed: int = 1,
                   state_rate_hz: float = 30.0, airframe: str | None = None,
                   delay_s: float = 0.0, reference_offset_enu_m=(0.0, 0.0, 0.0),
                   estimate=None) -> dict:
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
    reference_offset_enu_m : array_like (3,)
        Shift of the whole mission from the arming position [m]: a start with that position
        error (the saturated-start case).
    estimate : sitl_plant.airframe.ReportingModel, optional
        What the plant reports (default: the airframe's own reporting model).

    Returns
    -------
    dict
        :func:`~offboard_fxt.runtime.flightlog.tracking_metrics` after takeoff, ``takeoff``
        (:func:`~offboard_fxt.runtime.flightlog.takeoff_metrics`), ``saturated_ticks``,
        ``observer_z_clip_ticks`` (the observer's vertical estimate at its clip), and per
        tick arrays: ``t_s``, ``err_m``, ``err_enu_m`` (N, 3), ``segment``, ``thrust_norm``,
        ``roll_cmd_rad``, ``pitch_cmd_rad``, ``tilt_cmd_rad``, ``saturated``, ``khat`` (N, 3),
        ``lifted_off``, ``vel_enu_m_s`` (N, 3, the velocity the controller saw).
    """
    from sitl_plant.vehicle import SimVehicle

    veh = SimVehicle(airframe, disturbance=disturbance, seed=seed, estimate=estimate)
    veh.arm()
    sup = Supervisor(plan.safety)
    st0 = veh.reported
    origin = frames.ned_to_enu(st0.pos_ned_m) + np.asarray(reference_offset_enu_m, dtype=float)
    q0 = frames.q_ned_frd_to_enu_flu(st0.q_wxyz)
    traj = plan.make_trajectory(frames.quat_to_euler_zyx(q0)[2])
    step = plan.make_step()
    z_clip = 0
    dt = 1.0 / state_rate_hz
    ts, es, kinds = [], [], []
    log: dict[str, list] = {k: [] for k in ("err", "thrust", "roll", "pitch", "tilt", "sat", "khat", "lifted",
                                            "vel")}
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
        lifted = not s.on_ground  # the plant's truth stands for the autopilot's landed state
        if not step.started:
            step.reset(state, _ref(traj, 0.0, s.t_s, origin), lifted_off=lifted)
        tt = step.reference_time_s(s.t_s, lifted)
        if tt >= traj.duration_s:
            break
        # with delay compensation the reference is the one at the time the command acts
        ahead = lag * dt if step.predicts else 0.0
        ref = _ref(traj, tt + ahead, s.t_s, origin)
        out = step.update(state, ref, delay_s=lag * dt, lifted_off=lifted)
        z_clip += bool(step.observer_at_bound()[0][2])
        sp = encode_step_output(out, rate_feedforward=plan.runtime.rate_feedforward)
        fault = sup.check_command(out.q_wxyz, out.thrust_norm)
        if fault is not None:
            raise FlightError(f"in-process flight: {fault.message}")
        queue.append(sp)
        if len(queue) > lag:
            sent = queue.pop(0)
            veh.set_attitude_target(sent.q_wxyz_ned_frd, sent.thrust_norm)
        # the tracking error is against the reference of the state's own time
        ref_now = _ref(traj, tt, s.t_s, origin) if ahead > 0.0 else ref
        err = state.pos_enu_m - ref_now.pos_enu_m
        ts.append(s.t_s)
        es.append(float(np.linalg.norm(err)))
        kinds.append(traj.segment_at(tt)[1])
        r, p, _ = frames.quat_to_euler_zyx(out.q_wxyz)
        for key, val in (("err", err), ("thrust", out.thrust_norm), ("roll", r), ("pitch", p),
                         ("tilt", out.tilt_rad()), ("sat", out.saturated),
                         ("khat", out.diagnostics.khat), ("lifted", lifted),
                         ("vel", state.vel_enu_m_s)):
            log[key].append(val)
        veh.step(dt)
    t = np.asarray(ts)
    e = np.asarray(es)
    k = np.asarray(kinds, dtype=object)
    mask = np.zeros(t.size, dtype=bool)
    idx = np.nonzero(k == "takeoff")[0]
    mask[(idx[-1] + 1 if idx.size else 0):] = True
    out = tracking_metrics(t, e, mask, plan.runtime.settle_band_m)
    err3 = np.asarray(log["err"], dtype=float).reshape(-1, 3)
    out.update(
        takeoff=takeoff_metrics(t, e, err3[:, 2], k), saturated_ticks=step.saturated_ticks,
        observer_z_clip_ticks=z_clip,
        t_s=t, err_m=e, err_enu_m=err3, segment=k, thrust_norm=np.asarray(log["thrust"], dtype=float),
        roll_cmd_rad=np.asarray(log["roll"], dtype=float), pitch_cmd_rad=np.asarray(log["pitch"], dtype=float),
        tilt_cmd_rad=np.asarray(log["tilt"], dtype=float), saturated=np.asarray(log["sat"], dtype=bool),
        khat=np.asarray(log["khat"], dtype=float).reshape(-1, 3), lifted_off=np.asarray(log["lifted"], dtype=bool),
        vel_enu_m_s=np.asarray(log["vel"], dtype=float).reshape(-1, 3),
    )
    return out
