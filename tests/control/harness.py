"""In-process flight harness with the impairments real autopilots have: a slower motor lag, a
lighter or weaker airframe, velocity-estimate noise, estimate delay, setpoint transport delay and
loss, and an arming delay + spool-up during which thrust is ignored (ArduCopter).

The plant is ``sitl_plant.vehicle.SimVehicle`` (its physics, PX4-like attitude loop and ground
contact); the impairments are applied here, between the plant and the controller, so the
controller sees what an autopilot would report. It is a test and tuning aid, not a product
path: the MAVLink runtime is what ships.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from offboard_fxt import frames
from offboard_fxt.runtime.supervisor import Supervisor
from offboard_fxt.types import Reference, VehicleState


@dataclass(frozen=True)
class Impairments:
    """What sits between the plant and the controller.

    Attributes
    ----------
    state_rate_hz : float
        Rate of state samples [Hz] (LOCAL_POSITION_NED on PX4 SIH and ArduCopter: ~30 Hz).
    vel_noise_m_s : float
        Std of white noise on the reported velocity [m/s] (PX4 SIH: 0.021 m/s).
    pos_noise_m : float
        Std of white noise on the reported position [m].
    state_delay_s : float
        Age of the reported estimate when it arrives [s] (estimator + telemetry delay).
    setpoint_delay_s : float
        Transport delay of every setpoint [s].
    loss : float
        Probability that a setpoint (and, independently, a state sample) is lost.
    arming_delay_s, spool_s : float
        After arming, thrust is ignored for ``arming_delay_s`` then ramps to the command over
        ``spool_s`` (ArduCopter: 2 s, MOT_SPOOL_TIME 0.5 s).
    seed : int
        Noise and loss seed.
    """

    state_rate_hz: float = 30.0
    vel_noise_m_s: float = 0.0
    pos_noise_m: float = 0.0
    state_delay_s: float = 0.0
    setpoint_delay_s: float = 0.0
    loss: float = 0.0
    arming_delay_s: float = 0.0
    spool_s: float = 0.0
    seed: int = 3


def airframe(name: str = "x500", **changes):
    """A bundled ``sitl_plant`` airframe with fields replaced, e.g. a slower motor lag.

    ``sih_quadx`` builds PX4 SIH's published quadx (1 kg, 4 x 5 N, 50 ms motors, KDV 1.0) from
    the x500 geometry when the plant does not bundle it.
    """
    from sitl_plant.airframe import load_airframe

    try:
        base = load_airframe(name)
    except Exception:
        if name != "sih_quadx":
            raise
        base = dataclasses.replace(
            load_airframe("x500"), name="sih_quadx", mass_kg=1.0, g_m_s2=9.81,
            inertia_kg_m2=(0.025, 0.025, 0.030), hover_thrust=1.0 * 9.81 / 20.0,
            motor_tau_up_s=0.05, motor_tau_down_s=0.05, drag_lin_n_s_m=(1.0, 1.0, 1.0),
            drag_ang_n_m_s=(0.025, 0.025, 0.025))
    return dataclasses.replace(base, **changes) if changes else base


@dataclass
class FlightRecord:
    """Per-tick record of a harness flight (controller ticks at the state rate)."""

    t: list = field(default_factory=list)
    err: list = field(default_factory=list)
    pos: list = field(default_factory=list)
    ref: list = field(default_factory=list)
    ref_offset: list = field(default_factory=list)
    err_vec: list = field(default_factory=list)
    seg: list = field(default_factory=list)
    thrust_norm: list = field(default_factory=list)
    tilt_cmd: list = field(default_factory=list)
    roll_cmd: list = field(default_factory=list)
    pitch_cmd: list = field(default_factory=list)
    sat: list = field(default_factory=list)
    khat: list = field(default_factory=list)
    dhat: list = field(default_factory=list)
    compute_s: list = field(default_factory=list)

    def arrays(self) -> dict:
        return {k: np.asarray(v, dtype=object if k == "seg" else float) for k, v in vars(self).items()}


TOUCHDOWN_S = 0.5
"""Ground contact during the landing after which the flight ends if the runtime's touchdown
decision has not ended it before (PX4's land detector as the plant models it) [s]."""


def fly(plan, frame, imp: Impairments = Impairments(), *, disturbance: str = "case1",
        seed: int = 1, initial_offset_m=(0.0, 0.0, 0.0), step_factory=None,
        duration_s: float | None = None) -> dict:
    """Fly ``plan`` on ``frame`` through ``imp``; return metrics and the record.

    Parameters
    ----------
    plan : FlightPlan
        Mission plan (its controller, trajectory, thrust model, safety).
    frame : Airframe
        Plant airframe.
    imp : Impairments
        Link and estimate impairments.
    disturbance : str
        Plant disturbance.
    initial_offset_m : sequence of 3 floats
        Added to the reference origin: the vehicle starts this far from the path (ENU).
    step_factory : callable (plan) -> ControlStep, optional
        The per-tick control step (default: ``plan.make_step()``, as every runtime does).
    duration_s : float, optional
        Stop earlier than the trajectory's end.

    Returns
    -------
    dict
        ``metrics`` (see :func:`metrics`), ``rec`` (arrays) and ``ended``: why the flight ended
        (``end`` of the trajectory, ``touchdown`` in the landing, ``command fault``, ``diverged``).
    """
    import time

    from offboard_fxt.control.robust import LiftoffDetector, TouchdownDetector
    from offboard_fxt.flights.mission import _level_setpoint, plant_accel_up
    from offboard_fxt.link.setpoint import encode_step_output
    from sitl_plant.vehicle import SimVehicle

    rng = np.random.default_rng(imp.seed)
    veh = SimVehicle(frame, disturbance=disturbance, seed=seed)
    veh.arm()
    t_arm = veh.t_s
    st0 = veh.reported if hasattr(veh, "reported") else veh.state
    truth0 = frames.ned_to_enu(veh.state.pos_ned_m)
    # the mission is flown about the arming position as the autopilot reports it
    origin = frames.ned_to_enu(st0.pos_ned_m) + np.asarray(initial_offset_m, dtype=float)
    q0 = frames.q_ned_frd_to_enu_flu(st0.q_wxyz)
    traj = plan.make_trajectory(frames.quat_to_euler_zyx(q0)[2])
    step = step_factory(plan) if step_factory is not None else plan.make_step()
    # the runtime's lift-off decision (the gate's, with the vehicle's motor lag), fed with the
    # thrust sent and the plant's accelerometer
    gate = plan.step.liftoff
    det = gate.detector(plan.thrust.g_m_s2) if gate is not None else LiftoffDetector()
    # and its touchdown decision: the land segment descends through the estimated ground until
    # the real one stops it, so past the contact the reference goes on below the vehicle
    touchdown = TouchdownDetector(g_m_s2=plan.thrust.g_m_s2)
    last_thrust_norm = 0.0
    imu_rng = np.random.default_rng([imp.seed, 0x1A1])
    thrust_frac = 0.0
    dt = 1.0 / imp.state_rate_hz
    sub = max(1, int(round(dt / veh.dt_s)))
    t_end = traj.duration_s if duration_s is None else min(duration_s, traj.duration_s)
    states: deque = deque()        # (arrival time, VehicleState)
    setpoints: deque = deque()     # (apply time, q_ned_frd, thrust_norm)
    rec = FlightRecord()
    sup = Supervisor(plan.safety)
    t_sample = veh.t_s             # next state sample (the autopilot's stream)
    done = False
    t_contact = None               # start of the ground contact during the landing
    ended = "stopped"              # why the flight ended: end, touchdown, command fault, diverged
    while not done:
        now = veh.t_s
        if now >= t_sample - 0.5 * veh.dt_s:
            t_sample += sub * veh.dt_s
            # what the autopilot reports (the airframe's reporting model: noise, wander, delay)
            s = veh.reported if hasattr(veh, "reported") else veh.state
            if rng.random() >= imp.loss:
                vel = frames.ned_to_enu(s.vel_ned_m_s) + rng.normal(0.0, imp.vel_noise_m_s, 3) * (imp.vel_noise_m_s > 0)
                pos = frames.ned_to_enu(s.pos_ned_m) + rng.normal(0.0, imp.pos_noise_m, 3) * (imp.pos_noise_m > 0)
                vs = VehicleState(t_s=s.t_s, pos_enu_m=pos, vel_enu_m_s=vel,
                                  q_wxyz=frames.q_ned_frd_to_enu_flu(s.q_wxyz),
                                  omega_flu_rad_s=frames.frd_to_flu(s.omega_frd_rad_s))
                states.append((now + imp.state_delay_s, vs))
        while states and states[0][0] <= now + 1e-9:
            _, state = states.popleft()
            lifted = det.update(state.t_s, float(state.pos_enu_m[2] - origin[2] + initial_offset_m[2]),
                                float(state.vel_enu_m_s[2]), thrust_frac, plant_accel_up(veh, imu_rng))
            if not step.started:
                step.reset(state, _ref(traj, 0.0, state.t_s, origin), lifted_off=lifted)
            tt = step.reference_time_s(
                state.t_s, lifted, lambda st=state: traj.time_at_rise(float(st.pos_enu_m[2] - origin[2])))
            if tt >= t_end:
                done, ended = True, "end"
                break
            # touchdown ends the flight as in the runtime, at the autopilot's landed state (the
            # plant's PX4-like detector: 0.5 s of ground contact): past it the ground holds the
            # vehicle wherever the wandering estimate puts the reference
            landing = det.lifted and traj.segment_at(tt)[1] == "land"
            if landing and touchdown.update(
                    state.t_s, float(state.vel_enu_m_s[2]), thrust_frac,
                    float(state.pos_enu_m[2] - _ref(traj, tt, state.t_s, origin).pos_enu_m[2]),
                    float(state.pos_enu_m[2] - origin[2] + step.reference_offset_enu_m[2])):
                done, ended = True, "touchdown"
                break
            if veh.state.on_ground and landing:
                t_contact = now if t_contact is None else t_contact
                if now - t_contact >= TOUCHDOWN_S:
                    done, ended = True, "touchdown"
                    break
            else:
                t_contact = None
            if landing and touchdown.contact_suspected:
                # as the runtime: level on the thrust it descended with until the stop is
                # confirmed (the step does not see it)
                level = _level_setpoint(state, last_thrust_norm)
                setpoints.append((now + imp.setpoint_delay_s, level.q_wxyz_ned_frd, level.thrust_norm))
                continue
            # the command acts after the state's age plus the setpoint's transport delay (both
            # known to the runtime: vehicle timestamps and the TIMESYNC round trip)
            delay = (now - state.t_s) + imp.setpoint_delay_s
            ref = _ref(traj, tt + (delay if step.predicts else 0.0), state.t_s, origin)
            w0 = time.perf_counter()
            out = step.update(state, ref, delay_s=delay, lifted_off=lifted)
            sp = encode_step_output(out, rate_feedforward=plan.runtime.rate_feedforward)
            rec.compute_s.append(time.perf_counter() - w0)
            thrust_frac = out.thrust_n / plan.thrust.hover_force_n
            last_thrust_norm = sp.thrust_norm
            if sup.check_command(out.q_wxyz, out.thrust_norm) is not None:
                done, ended = True, "command fault"
                break
            if rng.random() >= imp.loss:
                setpoints.append((now + imp.setpoint_delay_s, sp.q_wxyz_ned_frd, sp.thrust_norm))
            ref_now = _ref(traj, tt, state.t_s, origin)
            rec.t.append(tt)
            ev = state.pos_enu_m - ref_now.pos_enu_m - step.reference_offset_enu_m
            rec.err.append(float(np.linalg.norm(ev)))
            rec.err_vec.append(np.asarray(ev, dtype=float))
            rec.pos.append(np.asarray(frames.ned_to_enu(veh.state.pos_ned_m)) - truth0)
            rec.ref.append(np.asarray(ref_now.pos_enu_m) - origin)
            rec.ref_offset.append(np.array(step.reference_offset_enu_m, dtype=float))
            rec.seg.append(traj.segment_at(tt)[1])
            rec.thrust_norm.append(sp.thrust_norm)
            rec.tilt_cmd.append(math.degrees(out.tilt_rad()))
            roll_c, pitch_c, _ = frames.quat_to_euler_zyx(out.q_wxyz)
            rec.roll_cmd.append(roll_c)
            rec.pitch_cmd.append(pitch_c)
            rec.sat.append(bool(out.saturated))
            rec.khat.append(np.nan_to_num(out.diagnostics.khat))
            rec.dhat.append(np.asarray(out.diagnostics.dhat, dtype=float))
        if done:
            break
        while setpoints and setpoints[0][0] <= now + 1e-9:
            _, q, thr = setpoints.popleft()
            since = now - t_arm
            if since < imp.arming_delay_s:
                thr = 0.0
            elif imp.spool_s > 0 and since < imp.arming_delay_s + imp.spool_s:
                thr = thr * (since - imp.arming_delay_s) / imp.spool_s
            veh.set_attitude_target(q, thr)
        # advance to the next event (a sample, a state or a setpoint arrival), to the physics step
        t_ev = min([t_sample] + [q_[0][0] for q_ in (states, setpoints) if q_])
        veh.advance(max(1, int(round((t_ev - veh.t_s) / veh.dt_s))))
        if not all(np.isfinite(veh.state.pos_ned_m)) or abs(veh.state.pos_ned_m[2]) > 50:
            ended = "diverged"
            break
    arr = rec.arrays()
    return {"metrics": metrics(arr, dt), "rec": arr, "ended": ended}


def _ref(traj, tt: float, t_s: float, origin) -> Reference:
    r = traj.sample(tt)
    return Reference(t_s=t_s, pos_enu_m=np.asarray(r.pos_enu_m) + origin, vel_enu_m_s=r.vel_enu_m_s,
                     acc_enu_m_s2=r.acc_enu_m_s2, yaw_rad=r.yaw_rad, yaw_rate_rad_s=r.yaw_rate_rad_s,
                     yaw_acc_rad_s2=r.yaw_acc_rad_s2, jerk_enu_m_s3=r.jerk_enu_m_s3)


def _peak_db(x: np.ndarray, fs: float, f_min: float = 1.0) -> tuple[float, float]:
    """Largest spectral peak above ``f_min`` over its neighbourhood [dB], and its frequency [Hz].

    The neighbourhood of a local maximum at ``f`` is the power-law trend (a line in log-log)
    fitted to the Welch spectrum over ``[f/2, 2f]`` without the peak's own +-0.3 Hz, so a
    spectrum that merely falls with frequency scores 0 dB and a resonance stands out. Bins 60 dB
    under the spectrum's maximum are not considered. Returns ``(-inf, nan)`` when no bin
    qualifies.
    """
    from scipy.signal import welch

    if x.size < 64:
        return math.nan, math.nan
    f, p = welch(x - x.mean(), fs=fs, nperseg=min(256, x.size))
    best, fbest = -math.inf, math.nan
    # a bin 60 dB under the spectrum's maximum (an amplitude under 0.1 % of the dominant
    # component, e.g. 1e-5 of hover thrust) is numerically there but physically nothing
    floor = 1e-6 * float(p.max())
    for i in np.nonzero(f > f_min)[0]:
        if i + 1 >= f.size or p[i] <= floor or p[i] < p[i - 1] or p[i] < p[i + 1]:
            continue
        band = (f > f[i] / 2) & (f < 2 * f[i]) & (np.abs(f - f[i]) > 0.3) & (p > 0)
        if band.sum() < 3:
            continue
        k, c = np.polyfit(np.log(f[band]), np.log(p[band]), 1)
        trend = math.exp(c + k * math.log(f[i]))
        db = 10 * math.log10(p[i] / trend)
        if db > best:
            best, fbest = db, float(f[i])
    return best, fbest


HIGH_PASS_HZ = 0.2
"""Corner of the high-pass of the ``*_hp_*`` figures [Hz] (the wander's energy lies below it:
10 s correlation; the loops' position bandwidths lie above it)."""


def _hp_rms(x: np.ndarray, mask: np.ndarray, dt: float) -> float:
    """3-D RMS over ``mask`` of ``x`` (N, 3) high-passed at :data:`HIGH_PASS_HZ` (2nd-order
    Butterworth, forward and backward)."""
    from scipy.signal import butter, sosfiltfilt

    if mask.sum() < 64:
        return math.nan
    sos = butter(2, HIGH_PASS_HZ, btype="highpass", fs=1.0 / dt, output="sos")
    y = sosfiltfilt(sos, np.asarray(x, dtype=float)[mask], axis=0)
    return float(np.sqrt(np.mean(np.sum(y ** 2, axis=1))))


def metrics(a: dict, dt: float) -> dict:
    """Tracking and smoothness figures of a harness record.

    ``rmse_after_takeoff_m``: from the end of the take-off segment to the end; ``takeoff_*``: the
    take-off segment and the following hold (overshoot = highest height above the final take-off
    reference); ``thrust_std_frac``: std of the thrust command during tracking over hover;
    ``sat_frac``: saturated ticks over all ticks; ``thrust_peak_db``/``tilt_peak_db``: the largest
    spectral peak above 1 Hz over its neighbourhood during tracking.
    """
    t, e, seg = a["t"], a["err"], a["seg"]
    if t.size == 0:
        return {}
    is_to = seg == "takeoff"
    idx = np.nonzero(is_to)[0]
    start = idx[-1] + 1 if idx.size else 0
    after = np.zeros(t.size, bool)
    after[start:] = True
    trk = np.isin(seg, ["helix", "line", "hold", "goto", "waypoints", "figure8", "circle"]) & after
    out = {
        "duration_s": float(t[-1]),
        "rmse_after_takeoff_m": float(np.sqrt(np.mean(e[after] ** 2))) if after.any() else math.nan,
        "peak_after_takeoff_m": float(e[after].max()) if after.any() else math.nan,
        "rmse_tracking_m": float(np.sqrt(np.mean(e[trk] ** 2))) if trk.any() else math.nan,
        # against the plant's truth (the estimate can wander from it; the loop cannot know)
        "rmse_truth_tracking_m": (float(np.sqrt(np.mean(np.sum((a["pos"][trk] - a["ref"][trk]) ** 2, axis=1))))
                                  if trk.any() else math.nan),
        # the true vehicle against the reference it was flying (the lift-off's offset included)
        # from the end of the take-off, as rmse_after_takeoff_m against the estimate
        "rmse_truth_after_takeoff_m": (float(np.sqrt(np.mean(np.sum(
            (a["pos"][after] - a["ref"][after] - a["ref_offset"][after]) ** 2, axis=1))))
            if after.any() else math.nan),
        # the same above HIGH_PASS_HZ (zero-phase): what a loop can change, without the
        # estimate's slow wander, which it follows whatever its gains
        "rmse_truth_hp_after_takeoff_m": _hp_rms(a["pos"] - a["ref"] - a["ref_offset"], after, dt),
        "rmse_hp_after_takeoff_m": _hp_rms(a["err_vec"], after, dt),
        "sat_frac": float(np.mean(a["sat"])),
        "khat_max": float(np.max(a["khat"])) if a["khat"].size else math.nan,
        "compute_p99_ms": float(np.percentile(a["compute_s"], 99) * 1e3),
    }
    if idx.size:
        z = a["pos"][:, 2]
        z_ref_final = a["ref"][idx[-1], 2]
        # overshoot window: take-off and the 3 s after it
        win = (t >= t[idx[0]]) & (t <= t[idx[-1]] + 3.0)
        out["takeoff_overshoot_m"] = float(max(0.0, z[win].max() - z_ref_final))
        out["takeoff_rmse_m"] = float(np.sqrt(np.mean(e[is_to] ** 2)))
        out["takeoff_peak_m"] = float(e[win].max())
    if trk.sum() > 64:
        thr = a["thrust_norm"][trk]
        hover = float(np.median(thr))
        out["thrust_std_frac"] = float(np.std(thr) / hover)
        out["thrust_peak_db"], out["thrust_peak_hz"] = _peak_db(thr, 1.0 / dt)
        out["tilt_peak_db"], out["tilt_peak_hz"] = _peak_db(a["tilt_cmd"][trk], 1.0 / dt)
        out["sat_frac_tracking"] = float(np.mean(a["sat"][trk]))
    return out


def plan_for(mission_path: str, frame, *, hover_thrust: float | None = None, gains=None,
             observer=None, vehicle: dict | None = None, loop: dict | None = None,
             controller: str | None = None):
    """FlightPlan of a mission file flown on ``frame``: the vehicle section takes the airframe's
    mass, gravity and hover thrust (as a user would configure them), plus ``vehicle`` fields."""
    from offboard_fxt.control.config import make_gains, make_observer_params
    from offboard_fxt.mission import load_mission
    from offboard_fxt.runtime.plan import plan_from_mission

    m = load_mission(mission_path)
    v = dataclasses.replace(m.vehicle, mass_kg=frame.mass_kg, g_m_s2=frame.g_m_s2,
                            hover_thrust=frame.hover_thrust if hover_thrust is None else hover_thrust,
                            thrust_max_n=frame.max_thrust_n,
                            thrust_lag_s=0.5 * (frame.motor_tau_up_s + frame.motor_tau_down_s),
                            **(vehicle or {}))
    m = dataclasses.replace(m, vehicle=v)
    if controller is not None:
        m = dataclasses.replace(m, controller=dataclasses.replace(
            m.controller, name=controller, gains=make_gains(controller, gains)))
    elif gains is not None:
        m = dataclasses.replace(m, controller=dataclasses.replace(
            m.controller, gains=make_gains(m.controller.name, gains)))
    if observer is not None:
        m = dataclasses.replace(m, observer=make_observer_params(observer))
    if loop is not None:
        from offboard_fxt.control.config import make_loop_options
        from offboard_fxt.mission.model import LoopConfig

        loop = dict(loop)
        top = {k: loop.pop(k) for k in ("thrust_lag", "setpoint_delay_s", "takeoff_gate",
                                         "takeoff_ramp_s", "takeoff_tilt_max_deg",
                                         "tilt_activity_max_deg") if k in loop}
        if "tilt_rate_max_deg_s" in loop:
            loop["tilt_rate_max_rad_s"] = math.radians(loop.pop("tilt_rate_max_deg_s"))
        m = dataclasses.replace(m, loop=LoopConfig(options=make_loop_options(loop), **top))
    return plan_from_mission(m)
