"""The same mission, same controller and same plant model, in-process: no sockets, no clock.

The reference for "how much does MAVLink cost": states are sampled at the telemetry rate the
plant streams (LOCAL_POSITION_NED, 30 Hz), converted with the same frames functions, and each
setpoint reaches the plant's inner loop at once. The states are what the plant reports (its
airframe's estimate: noise, wander, delay; the truth for an airframe without one), the landed
state is its autopilot's land detector (as EXTENDED_SYS_STATE would report it), and a crash is
judged from those reports and the autopilot's messages as over MAVLink
(:class:`~offboard_fxt.runtime.crash.CrashMonitor`): it ends the flight with
:class:`~offboard_fxt.errors.FlightCrashed`. The plant (``sitl_plant.vehicle.SimVehicle``) is
imported only when this runs.
"""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt import frames
from offboard_fxt.control.robust import TouchdownDetector
from offboard_fxt.errors import FlightCrashed, FlightError
from offboard_fxt.link.setpoint import encode_step_output, idle_setpoint
from offboard_fxt.link.telemetry import LANDED_IN_AIR, LANDED_ON_GROUND
from offboard_fxt.runtime.crash import CrashMonitor
from offboard_fxt.runtime.flight import FlightPlan
from offboard_fxt.runtime.flightlog import takeoff_metrics, tracking_metrics
from offboard_fxt.runtime.supervisor import Supervisor, tilt_of
from offboard_fxt.types import Reference, VehicleState


def _ref(traj, tt: float, t_s: float, origin) -> Reference:
    r = traj.sample(tt)
    return Reference(t_s=t_s, pos_enu_m=np.asarray(r.pos_enu_m) + origin, vel_enu_m_s=r.vel_enu_m_s,
                     acc_enu_m_s2=r.acc_enu_m_s2, yaw_rad=r.yaw_rad, yaw_rate_rad_s=r.yaw_rate_rad_s,
                     yaw_acc_rad_s2=r.yaw_acc_rad_s2, jerk_enu_m_s3=r.jerk_enu_m_s3)


def plant_accel_up(veh, rng) -> float:
    """The accelerometer's vertical specific force [m/s^2] (ENU up, +g at rest) of an
    in-process plant, with the airframe's IMU noise (body z, armed while the rotors give
    thrust), as its HIGHRES_IMU would report it."""
    s = veh.state
    f_up = veh.airframe.g_m_s2 - float(s.accel_ned_m_s2[2])
    imu = veh.airframe.imu_noise
    if imu is not None:
        on = float(np.sum(s.rotor_thrust_n)) > 0.0
        f_up += float((imu.accel_std_m_s2 if on else imu.accel_std_idle_m_s2)[2]) * rng.standard_normal()
    return f_up


def _level_setpoint(state: VehicleState, thrust_norm: float):
    """Level at the vehicle's heading with ``thrust_norm``: the setpoint the MAVLink flight
    sends at and just before the touchdown."""
    return idle_setpoint(frames.yaw_enu_to_ned(frames.quat_to_euler_zyx(state.q_wxyz)[2]), thrust_norm)


CONTACT_FLOWN_M = 0.2
"""True height above the arming point the vehicle must have passed before a ground contact
counts as its touchdown [m] (the in-process flight's and the take-off bench's)."""


class _ContactWatch:
    """The plant's first ground contact after it flew, and from there on the largest tilt, the
    larger of the vehicle's own and the setpoint's in force (the one sent from the air
    included: over MAVLink the bench counts the same from the plant's truth log), and the largest
    normalised thrust in force."""

    def __init__(self, veh, truth_z0_m: float):
        self._veh = veh
        self._z0 = truth_z0_m
        self._flown = False
        self.in_force = (None, 0.0)
        self.t_s = math.nan
        self.tilt_max_deg = math.nan
        self.thrust_max = math.nan

    def after_step(self, q_sent_ned_frd, thrust_norm: float) -> None:
        st = self._veh.state
        self.in_force = (q_sent_ned_frd, thrust_norm)
        if not self._flown:
            self._flown = -float(st.pos_ned_m[2]) - self._z0 > CONTACT_FLOWN_M
            return
        if math.isnan(self.t_s):
            if not st.on_ground:
                return
            self.t_s = float(st.t_s)
            self.tilt_max_deg = self.thrust_max = 0.0
        own = tilt_of(frames.q_ned_frd_to_enu_flu(st.q_wxyz))
        cmd = 0.0 if q_sent_ned_frd is None else tilt_of(frames.q_ned_frd_to_enu_flu(np.asarray(q_sent_ned_frd)))
        self.tilt_max_deg = max(self.tilt_max_deg, math.degrees(max(own, cmd)))
        self.thrust_max = max(self.thrust_max, float(thrust_norm))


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
        ``observer_z_clip_ticks`` (the observer's vertical estimate at its clip), ``result``
        (``"ok"``), and per tick arrays: ``t_s``, ``err_m``, ``err_enu_m`` (N, 3),
        ``segment``, ``thrust_norm``, ``roll_cmd_rad``, ``pitch_cmd_rad``, ``yaw_cmd_rad``, ``tilt_cmd_rad``,
        ``saturated``, ``khat`` (N, 3), ``lifted_off``, ``vel_enu_m_s`` (N, 3, the velocity the
        controller saw), ``true_on_ground`` (the plant's truth: a foot touches the ground),
        ``true_height_m`` (the plant's true height above the arming point), ``dhat`` (N, 3, the
        observer's estimate [m/s^2]), ``pos_enu_m`` (N, 3, the reported position since arming),
        ``true_pos_enu_m`` (N, 3, the plant's true position since arming), ``true_err_enu_m`` (N,
        3, the true vehicle against the reference: ``err_enu_m`` less the estimate's error since
        arming); ``t_liftoff_s`` (vehicle time of the lift-off decision,
        NaN without a gate), ``t_touchdown_s`` (the touchdown decision, NaN if none) and
        ``tilt_after_touchdown_deg`` (the plant's largest true tilt in the 2 s after it, at the
        touchdown thrust, counted from its first ground contact; over the whole 2 s if it never
        touches); ``t_true_touchdown_s`` (vehicle time of the plant's first ground contact after
        it rose :data:`CONTACT_FLOWN_M`, NaN if none) and ``tilt_from_contact_deg`` (from there to the end, the
        largest of the vehicle's true tilt and the tilt of the setpoint in force, the one sent
        from the air before the contact included; NaN without a contact) and
        ``thrust_from_contact_norm`` (the largest normalised thrust in force over the same time).

    Raises
    ------
    FlightCrashed
        The vehicle crashed; its ``metrics`` hold the dict above up to the crash, with
        ``result`` ``"crashed"`` and ``crash`` (the :class:`~offboard_fxt.runtime.crash.Crash`).
    """
    from sitl_plant.vehicle import SimVehicle

    veh = SimVehicle(airframe, disturbance=disturbance, seed=seed, estimate=estimate)
    veh.arm()
    crashes = CrashMonitor()
    gate = plan.step.liftoff
    liftoff = gate.detector(plan.thrust.g_m_s2) if gate is not None else None
    sup = Supervisor(plan.safety)
    st0 = veh.reported
    truth_z0 = -float(veh.state.pos_ned_m[2])
    truth0_enu = frames.ned_to_enu(veh.state.pos_ned_m)
    est0_enu = frames.ned_to_enu(st0.pos_ned_m)
    origin = frames.ned_to_enu(st0.pos_ned_m) + np.asarray(reference_offset_enu_m, dtype=float)
    q0 = frames.q_ned_frd_to_enu_flu(st0.q_wxyz)
    traj = plan.make_trajectory(frames.quat_to_euler_zyx(q0)[2])
    # a plan's trajectory may be any object with sample and segment_at
    landing_height = getattr(traj, "landing_height_at", None)
    step = plan.make_step()
    z_clip = 0
    dt = 1.0 / state_rate_hz
    ts, es, kinds = [], [], []
    log: dict[str, list] = {k: [] for k in ("err", "thrust", "roll", "pitch", "yaw", "tilt", "sat", "khat", "lifted",
                                            "vel", "ground", "truth_z", "dhat", "pos", "truth_pos")}
    lag = max(0, int(round(delay_s * state_rate_hz)))
    queue: list = []
    imu_rng = np.random.default_rng([int(seed), 0x1A1])
    thrust_frac = 0.0
    t_lift = np.nan
    touchdown = TouchdownDetector(g_m_s2=plan.thrust.g_m_s2)
    t_td = np.nan
    post_tilt = post_tilt_air = 0.0
    touched = False
    last_thrust_norm = 0.0
    contact = _ContactWatch(veh, truth_z0)
    while True:
        s = veh.reported
        state = VehicleState(
            t_s=s.t_s,
            pos_enu_m=frames.ned_to_enu(s.pos_ned_m),
            vel_enu_m_s=frames.ned_to_enu(s.vel_ned_m_s),
            q_wxyz=frames.q_ned_frd_to_enu_flu(s.q_wxyz),
            omega_flu_rad_s=frames.frd_to_flu(s.omega_frd_rad_s),
        )
        # lifted off: the autopilot's landed state (its land detector, what EXTENDED_SYS_STATE
        # reports) or, with a lift-off gate, the same decision the MAVLink flight makes
        landed_state = LANDED_ON_GROUND if veh.landed else LANDED_IN_AIR
        if liftoff is None:
            lifted = landed_state != LANDED_ON_GROUND
        else:
            lifted = liftoff.update(s.t_s, float(state.pos_enu_m[2]), float(state.vel_enu_m_s[2]),
                                    thrust_frac, plant_accel_up(veh, imu_rng))
            if lifted and np.isnan(t_lift):
                t_lift = s.t_s
        texts = [text for _, text in veh.events]
        veh.events.clear()
        crash = crashes.update(s.t_s, tilt_of(state.q_wxyz), float(state.pos_enu_m[2] - origin[2]
                                                                  + reference_offset_enu_m[2]),
                               veh.armed, texts)
        if crash is not None:
            break
        if not step.started:
            step.reset(state, _ref(traj, 0.0, s.t_s, origin), lifted_off=lifted)
        tt = step.reference_time_s(s.t_s, lifted,
                                   lambda st=state: traj.time_at_rise(float(st.pos_enu_m[2] - origin[2])))
        if tt >= traj.duration_s:
            break
        if traj.segment_at(tt)[1] == "land" and (liftoff is None or liftoff.lifted) and (
                veh.landed or touchdown.update(
                    s.t_s, float(state.vel_enu_m_s[2]), thrust_frac,
                    float(state.pos_enu_m[2] - _ref(traj, tt, s.t_s, origin).pos_enu_m[2]),
                    float(state.pos_enu_m[2] - origin[2] + reference_offset_enu_m[2]))):
            # touchdown: as the MAVLink flight does, level at the touchdown thrust while the
            # autopilot's own landing takes over; the plant stands 2 s on the ground
            t_td = s.t_s
            idle = _level_setpoint(state, plan.runtime.touchdown_thrust)
            for _ in range(int(round(2.0 * state_rate_hz))):
                veh.set_attitude_target(idle.q_wxyz_ned_frd, idle.thrust_norm)
                veh.step(dt)
                contact.after_step(idle.q_wxyz_ned_frd, idle.thrust_norm)
                tilt_now = math.degrees(tilt_of(frames.q_ned_frd_to_enu_flu(veh.state.q_wxyz)))
                touched = touched or veh.state.on_ground
                post_tilt = max(post_tilt, tilt_now) if touched else post_tilt
                post_tilt_air = max(post_tilt_air, tilt_now)
            break
        if traj.segment_at(tt)[1] == "land" and touchdown.contact_suspected:
            # as the MAVLink flight does: level on the thrust it descended with until the
            # impact is confirmed
            level = _level_setpoint(state, last_thrust_norm)
            veh.set_attitude_target(level.q_wxyz_ned_frd, level.thrust_norm)
            veh.step(dt)
            contact.after_step(level.q_wxyz_ned_frd, level.thrust_norm)
            continue
        # with delay compensation the reference is the one at the time the command acts
        ahead = lag * dt if step.predicts else 0.0
        ref = _ref(traj, tt + ahead, s.t_s, origin)
        out = step.update(state, ref, delay_s=lag * dt, lifted_off=lifted,
                          landing_height_m=landing_height(tt + ahead) if landing_height is not None else None)
        z_clip += bool(step.observer_at_bound()[0][2])
        sp = encode_step_output(out, rate_feedforward=plan.runtime.rate_feedforward)
        fault = sup.check_command(out.q_wxyz, out.thrust_norm)
        if fault is not None:
            raise FlightError(f"in-process flight: {fault.message}")
        thrust_frac = out.thrust_n / plan.thrust.hover_force_n
        last_thrust_norm = out.thrust_norm
        queue.append(sp)
        if len(queue) > lag:
            sent = queue.pop(0)
            veh.set_attitude_target(sent.q_wxyz_ned_frd, sent.thrust_norm)
            contact.in_force = (sent.q_wxyz_ned_frd, sent.thrust_norm)
        # the tracking error is against the reference of the state's own time
        ref_now = _ref(traj, tt, s.t_s, origin) if ahead > 0.0 else ref
        err = state.pos_enu_m - ref_now.pos_enu_m - step.reference_offset_enu_m
        ts.append(s.t_s)
        es.append(float(np.linalg.norm(err)))
        kinds.append(traj.segment_at(tt)[1])
        r, p, y = frames.quat_to_euler_zyx(out.q_wxyz)
        for key, val in (("err", err), ("thrust", out.thrust_norm), ("roll", r), ("pitch", p), ("yaw", y),
                         ("tilt", out.tilt_rad()), ("sat", out.saturated),
                         ("khat", out.diagnostics.khat), ("lifted", lifted),
                         ("vel", state.vel_enu_m_s), ("ground", s.on_ground),
                         ("truth_z", -float(veh.state.pos_ned_m[2]) - truth_z0),
                         ("dhat", out.diagnostics.dhat), ("pos", state.pos_enu_m - est0_enu),
                         ("truth_pos", frames.ned_to_enu(veh.state.pos_ned_m) - truth0_enu)):
            log[key].append(val)
        veh.step(dt)
        contact.after_step(*contact.in_force)
    t = np.asarray(ts)
    e = np.asarray(es)
    k = np.asarray(kinds, dtype=object)
    mask = np.zeros(t.size, dtype=bool)
    idx = np.nonzero(k == "takeoff")[0]
    mask[(idx[-1] + 1 if idx.size else 0):] = True
    out = tracking_metrics(t, e, mask, plan.runtime.settle_band_m)
    err3 = np.asarray(log["err"], dtype=float).reshape(-1, 3)
    pos3 = np.asarray(log["pos"], dtype=float).reshape(-1, 3)
    truth3 = np.asarray(log["truth_pos"], dtype=float).reshape(-1, 3)
    # the truth's error: the same reference, with the estimate's error since arming taken out
    # (the mission is placed at the arming point, where the estimate's offset is the anchor)
    true_err3 = err3 - (pos3 - truth3)
    out.update(
        takeoff=takeoff_metrics(t, e, err3[:, 2], k), saturated_ticks=step.saturated_ticks,
        observer_z_clip_ticks=z_clip,
        t_s=t, err_m=e, err_enu_m=err3, segment=k, thrust_norm=np.asarray(log["thrust"], dtype=float),
        roll_cmd_rad=np.asarray(log["roll"], dtype=float), pitch_cmd_rad=np.asarray(log["pitch"], dtype=float),
        yaw_cmd_rad=np.asarray(log["yaw"], dtype=float),
        tilt_cmd_rad=np.asarray(log["tilt"], dtype=float), saturated=np.asarray(log["sat"], dtype=bool),
        khat=np.asarray(log["khat"], dtype=float).reshape(-1, 3), lifted_off=np.asarray(log["lifted"], dtype=bool),
        vel_enu_m_s=np.asarray(log["vel"], dtype=float).reshape(-1, 3),
        true_on_ground=np.asarray(log["ground"], dtype=bool),
        true_height_m=np.asarray(log["truth_z"], dtype=float), t_liftoff_s=float(t_lift),
        dhat=np.asarray(log["dhat"], dtype=float).reshape(-1, 3),
        t_touchdown_s=float(t_td), tilt_after_touchdown_deg=post_tilt if touched else post_tilt_air,
        t_true_touchdown_s=contact.t_s, tilt_from_contact_deg=contact.tilt_max_deg,
        thrust_from_contact_norm=contact.thrust_max,
        pos_enu_m=pos3, true_pos_enu_m=truth3, true_err_enu_m=true_err3,
        result="crashed" if crash is not None else "ok", crash=crash,
    )
    if crash is not None:
        raise FlightCrashed(crash.message, metrics=out)
    return out
