"""Many ``SimVehicle`` plants advanced at once by compiled loops: the same vehicles, faster.

:class:`Fleet` takes N vehicles, each a fully set up :class:`~sitl_plant.vehicle.SimVehicle`
(airframe, parameters, disturbance, IMU noise, reporting model, initial state), and moves their
state into arrays. :meth:`Fleet.advance` then runs what ``SimVehicle.step`` runs (the attitude
loop on its grid, the gyro, the rate loop and mixer, the physics, the truth history; the very
kernels of :mod:`sitl_plant._kernels`), and :meth:`Fleet.sample` what ``SimVehicle.reported``
reports (the reporting model's refresh on its grid, with the same draws), for all N in one call.
Every random draw comes from the vehicle's own generators in the order the single vehicle
would make it (drawn ahead, so the stream is the same), so a fleet of one reproduces a
``SimVehicle`` driven with the same setpoints (``tests/plant/test_fleet.py``).

The ground model is the vehicle's: the contact flags of the physics kernel, the crash latch
(tipped over with thrust: the rotors stop for good), PX4's land detector (its landed state holds
the rate loop's integrators) and PX4's crash reaction (lockdown, flight termination, disarm by
lockdown), all at the vehicle's 50 Hz and in its order; the reporting model's ground drift with
its own draws. What :class:`Fleet` does not keep: the autopilot's STATUSTEXTs
(``SimVehicle.events``) and the crash's text (``crash_reason``); :attr:`Fleet.crashed`,
:attr:`Fleet.crash_t_s` and :attr:`Fleet.armed` say what happened.

Supported: attitude setpoints (no rate setpoints, no injected attitude law), no arming delay,
no parameter change after the fleet is built, PX4's land detector and crash reaction without
climb-rate control (ArduCopter's are refused); the reporting model's white noise, delay and
ground drift (not its wander, velocity bias and inertial error, which :class:`Fleet` refuses).
"""

from __future__ import annotations

import math

import numpy as np

from sitl_plant._kernels import CONTACT, TIPPED, attitude_rate_setpoint, run_period
from sitl_plant._numba_cache import kernel
from sitl_plant.detectors import FLIGHTTERM_BREAKER, TOUCHDOWN_S

_GYRO_BLOCK = 4096
_LEVELISH = math.sin(math.radians(30.0) / 2) ** 2  # SimVehicle's (vehicle._LEVELISH)
_TOUCHDOWN_S = TOUCHDOWN_S

# Columns of Fleet.ap (the vehicle's, its land detector's and its crash reaction's state).
ARMED, CRASHED, CRASH_T, MOTORS_OFF, THRUST_OUT, LANDED = 0, 1, 2, 3, 4, 5
LD_LANDED, LD_AIRBORNE, LD_T_TAKEOFF, LD_CONTACT_SINCE, LD_LOW_SINCE, LD_ARMED, LD_CAN_TAKE_OFF = 6, 7, 8, 9, 10, 11, 12
CR_LOCKDOWN, CR_TERMINATED, CR_BAD_SINCE, CR_LOCKDOWN_T = 13, 14, 15, 16
N_AP = 17
# Columns of Fleet.apc (their parameters, read once).
C_LIM_R, C_LIM_R_RAD, C_LIM_P, C_LIM_P_RAD, C_TTRI, C_LKDOWN_TKO, C_KILL_DISARM, C_FLIGHTTERM = range(8)
C_THR, C_TRIG = 8, 9
N_APC = 10


@kernel
def _sample(t, k_now, hist, lag, rate_hz, dt, est_tick, est_t_tick, normals, draw_i, std, est_on, x,
            gyro_out, noisy, ap, ground, gd_on, gd, gd_cfg, gd_normals, gd_i, out):
    """Reported state of every vehicle into ``out`` (N, 13): position, velocity NED, q, rate
    (``Estimator.sample``; the ground drift ``gd`` (N, 3, 3): velocity, position and
    tilt-coupled velocity error)."""
    n_hist = hist.shape[1]
    for i in range(t.shape[0]):
        if est_on[i]:
            tick = int(math.floor(t[i] * rate_hz[i] + 1e-6))
            if tick != est_tick[i]:
                t_tick = tick / rate_hz[i]
                el = t_tick - est_t_tick[i] if est_tick[i] >= 0 else 0.0
                est_tick[i] = tick
                est_t_tick[i] = t_tick
                nz = normals[i, draw_i[i]]
                draw_i[i] += 1
                if el > 0.0 and gd_on[i]:
                    _ground_drift(i, el, ap[i, ARMED] != 0.0, ground[i], gd[i], gd_cfg[i], gd_normals, gd_i,
                                  x[i, 6], x[i, 7], x[i, 8], x[i, 9])
                k_tick = int(round(t_tick / dt))
                k = min(k_now[i], k_tick) - lag[i]
                k = max(k, k_now[i] - n_hist + 1, 0)
                h = hist[i, k % n_hist]
                for j in range(3):
                    out[i, j] = (h[j] + 0.0) + std[i, 0, j] * nz[6 + j]
                    out[i, 3 + j] = (h[3 + j] + 0.0) + std[i, 1, j] * nz[9 + j]
                    if gd_on[i]:
                        out[i, j] = out[i, j] + gd[i, 1, j]
                        out[i, 3 + j] = out[i, 3 + j] + (gd[i, 0, j] + gd[i, 2, j])
                q0, q1, q2, q3 = h[6], h[7], h[8], h[9]
                e0, e1, e2 = std[i, 2, 0] * nz[12], std[i, 2, 1] * nz[13], std[i, 2, 2] * nz[14]
                if e0 != 0.0 or e1 != 0.0 or e2 != 0.0:
                    en = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
                    if en > 0:
                        sn = math.sin(0.5 * en) / en
                        bw, bx, by, bz = math.cos(0.5 * en), e0 * sn, e1 * sn, e2 * sn
                        q0, q1, q2, q3 = (q0 * bw - q1 * bx - q2 * by - q3 * bz,
                                          q0 * bx + q1 * bw + q2 * bz - q3 * by,
                                          q0 * by - q1 * bz + q2 * bw + q3 * bx,
                                          q0 * bz + q1 * by - q2 * bx + q3 * bw)
                qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
                if q0 < 0:
                    qn = -qn
                out[i, 6], out[i, 7], out[i, 8], out[i, 9] = q0 / qn, q1 / qn, q2 / qn, q3 / qn
        else:
            for j in range(10):
                out[i, j] = x[i, j]
        for j in range(3):
            out[i, 10 + j] = gyro_out[i, j] if noisy[i] and ap[i, ARMED] != 0.0 else x[i, 10 + j]


@kernel
def _ground_drift(i, el, armed, on_ground, g, c, normals, gd_i, qw, qx, qy, qz):
    """``Estimator._ground_drift`` of vehicle ``i`` over ``el`` [s]: ``g`` (3, 3) velocity,
    position and tilt-coupled velocity error, ``c`` (10): velocity drift std (3), its time
    constant, the position's and the release time constants per axis (3) [s], the tilt coupling
    [m/s] and its time constant [s]; ``normals[i, gd_i[i]]`` the next draw of its own stream;
    ``q*`` the vehicle's attitude (body FRD to NED)."""
    if not armed:
        for j in range(3):
            g[0, j] = 0.0
            g[1, j] = 0.0
            g[2, j] = 0.0
        return
    gv = np.empty(3)
    gt = np.empty(3)
    if on_ground:
        a = math.exp(-el / c[3])
        s = math.sqrt(1 - a * a)
        z = normals[i, gd_i[i]]
        gd_i[i] += 1
        for j in range(3):
            gv[j] = a * g[0, j] + c[j] * s * z[j]
        b = math.exp(-el / c[4])
        ct = math.exp(-el / c[9])
        lean0 = -2.0 * (qx * qz + qw * qy)
        lean1 = -2.0 * (qy * qz - qw * qx)
        gt[0] = ct * g[2, 0] + (1.0 - ct) * (-c[8] * lean0)
        gt[1] = ct * g[2, 1] + (1.0 - ct) * (-c[8] * lean1)
        gt[2] = ct * g[2, 2] + (1.0 - ct) * (-c[8] * 0.0)
        for j in range(3):
            g[1, j] = b * g[1, j] + 0.5 * ((g[0, j] + g[2, j]) + (gv[j] + gt[j])) * el
            g[0, j] = gv[j]
            g[2, j] = gt[j]
    else:
        for j in range(3):
            a = math.exp(-el / c[5 + j])
            gv[j] = a * g[0, j]
            gt[j] = a * g[2, j]
            g[1, j] = a * g[1, j] + 0.5 * ((g[0, j] + g[2, j]) + (gv[j] + gt[j])) * el
            g[0, j] = gv[j]
            g[2, j] = gt[j]


@kernel
def _land_detector(t, armed, thrust_out, contact, a, c):
    """PX4's ``LandDetector.update`` without climb-rate control on the state row ``a``."""
    if not contact:
        a[LD_CONTACT_SINCE] = t
    if not armed:
        a[LD_ARMED] = 0.0
        a[LD_LANDED] = 1.0
        a[LD_AIRBORNE] = 0.0
        a[LD_LOW_SINCE] = math.nan
        return
    if a[LD_ARMED] == 0.0:
        a[LD_ARMED] = 1.0
        a[LD_AIRBORNE] = 0.0 if contact else 1.0
        a[LD_LOW_SINCE] = math.nan
        a[LD_CAN_TAKE_OFF] = 1.0
    if not contact:
        a[LD_AIRBORNE] = 1.0
    threshold = c[C_THR]
    if a[LD_LANDED] != 0.0:
        if thrust_out <= threshold:
            a[LD_CAN_TAKE_OFF] = 1.0
        lifts = a[LD_CAN_TAKE_OFF] != 0.0 and thrust_out > threshold
        if lifts or not contact:
            a[LD_LANDED] = 0.0
            a[LD_T_TAKEOFF] = t
            a[LD_LOW_SINCE] = math.nan
        return
    on_ground_s = t - a[LD_CONTACT_SINCE]
    if contact and thrust_out <= threshold:
        if math.isnan(a[LD_LOW_SINCE]):
            a[LD_LOW_SINCE] = t
    else:
        a[LD_LOW_SINCE] = math.nan
    # PX4 has no throttle condition on the touchdown (detectors: lower_limit = inf)
    touchdown = a[LD_AIRBORNE] != 0.0 and contact and on_ground_s >= _TOUCHDOWN_S
    settled = not math.isnan(a[LD_LOW_SINCE]) and t - a[LD_LOW_SINCE] >= c[C_TRIG]
    if touchdown or settled:
        a[LD_LANDED] = 1.0
        a[LD_CAN_TAKE_OFF] = 1.0 if thrust_out <= threshold else 0.0


@kernel
def _crash_reaction(t, landed, t_takeoff, roll, pitch, a, c):
    """PX4's ``CrashReaction.update`` (armed) on the state row ``a``; returns: disarm now."""
    if a[CR_LOCKDOWN] != 0.0:
        return t - a[CR_LOCKDOWN_T] + 1e-9 >= c[C_KILL_DISARM]
    bad = ((c[C_LIM_R] > 0 and abs(roll) > c[C_LIM_R_RAD])
           or (c[C_LIM_P] > 0 and abs(pitch) > c[C_LIM_P_RAD]))
    if not bad:
        a[CR_BAD_SINCE] = math.nan
        return False
    if math.isnan(a[CR_BAD_SINCE]):
        a[CR_BAD_SINCE] = t
    if t - a[CR_BAD_SINCE] + 1e-9 < c[C_TTRI]:
        return False
    if not math.isnan(t_takeoff) and t - t_takeoff < c[C_LKDOWN_TKO]:
        a[CR_LOCKDOWN] = 1.0
        a[CR_LOCKDOWN_T] = t
        return False
    if a[CR_TERMINATED] == 0.0 and c[C_FLIGHTTERM] != 0.0:
        a[CR_TERMINATED] = 1.0
    return False


@kernel
def _autopilot_checks(t, s, a, c, ground, thrust_sp_i):
    """``SimVehicle._autopilot_checks`` (PX4) of one vehicle: state record ``s``, row ``a``.
    Returns the thrust setpoint (zeroed by a disarm)."""
    armed = a[ARMED] != 0.0
    _land_detector(t, armed, a[THRUST_OUT], ground, a, c)
    a[LANDED] = a[LD_LANDED]
    if not armed:
        return thrust_sp_i
    w, qx, qy, qz = s.x[6], s.x[7], s.x[8], s.x[9]
    idle = math.isnan(a[CR_BAD_SINCE]) and a[CR_LOCKDOWN] == 0.0 and a[CR_TERMINATED] == 0.0
    if idle and qx * qx + qy * qy < _LEVELISH:
        return thrust_sp_i
    roll = math.atan2(2 * (w * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * qy - qz * qx))))
    disarm = _crash_reaction(t, a[LD_LANDED] != 0.0, a[LD_T_TAKEOFF], roll, pitch, a, c)
    a[MOTORS_OFF] = 1.0 if (a[CR_LOCKDOWN] != 0.0 or a[CR_TERMINATED] != 0.0) else 0.0
    if disarm:
        # SimVehicle.disarm
        a[ARMED] = 0.0
        for j in range(3):
            s.rs[j] = 0.0
        _land_detector(t, False, 0.0, ground, a, c)
        a[LANDED] = 1.0
        a[MOTORS_OFF] = 0.0
        return 0.0
    return thrust_sp_i


@kernel
def _advance(recs, cfgs, ground, t, k_now, thrust_sp, q_sp, att, rate_every, att_every, ld_every, ap,
             apc, ext_rows, ext_n, ext_grid, ext_interp, calm, gyro, gyro_i, noisy, hist, est_on, dt,
             n_steps):
    """``n_steps`` physics steps of every vehicle (``SimVehicle._substep`` in attitude mode, with
    the crash latch and, every ``ld_every`` steps, the land detector and the crash reaction)."""
    ext = np.zeros((1, 9))
    no_hist = np.zeros((1, 13))
    rate_sp = np.empty(3)
    for i in range(t.shape[0]):
        rec = recs[i:i + 1]
        cfg = cfgs[i:i + 1]
        s = rec[0]
        a = ap[i]
        for _ in range(n_steps):
            k = k_now[i]
            armed = a[ARMED] != 0.0
            control = armed and k % rate_every == 0
            if control and k % att_every == 0:
                attitude_rate_setpoint(s.x[6:10], q_sp[i], 0.0, att[i], rate_sp)
                for j in range(3):
                    s.rate_sp[j] = rate_sp[j]
            if calm[i]:
                for j in range(9):
                    ext[0, j] = 0.0
            else:
                xg = max(t[i], 0.0) / ext_grid[i]
                kk = int(xg)
                n_rows = ext_n[i]
                if kk >= n_rows - 1:
                    for j in range(9):
                        ext[0, j] = ext_rows[i, n_rows - 1, j]
                elif ext_interp[i]:
                    f = xg - kk
                    for j in range(9):
                        ext[0, j] = (1.0 - f) * ext_rows[i, kk, j] + f * ext_rows[i, kk + 1, j]
                else:
                    for j in range(9):
                        ext[0, j] = ext_rows[i, kk, j]
            thrust = thrust_sp[i]
            if a[MOTORS_OFF] != 0.0:
                # the autopilot's lockdown / flight termination: the motors stay stopped
                thrust = 0.0
                control = False
                for j in range(s.u.shape[0]):
                    s.u[j] = 0.0
            if control:
                a[THRUST_OUT] = thrust
            elif thrust == 0.0 or not armed:
                a[THRUST_OUT] = 0.0
            if a[CRASHED] != 0.0:
                # struck propellers: the rotors stay stopped whatever the autopilot commands
                thrust = 0.0
                control = False
                for j in range(s.u.shape[0]):
                    s.u[j] = 0.0
            landed = a[LANDED] != 0.0
            if not armed:
                for j in range(s.u.shape[0]):
                    s.u[j] = 0.0
            if control and noisy[i]:
                g = gyro_i[i]
                for j in range(3):
                    s.gyro_z[j] = gyro[i, g, j]
                gyro_i[i] = g + 1
            if est_on[i]:
                flags = run_period(rec, cfg, ground[i], thrust, False, control, landed, 1, ext,
                                   hist[i], k)
            else:
                flags = run_period(rec, cfg, ground[i], thrust, False, control, landed, 1, ext,
                                   no_hist, -1)
            ground[i] = (flags & CONTACT) != 0
            k_now[i] = k + 1
            t[i] += dt
            if (flags & TIPPED) != 0 and a[CRASHED] == 0.0:
                # SimVehicle._crash: the propellers strike the ground
                a[CRASHED] = 1.0
                a[CRASH_T] = t[i]
                for j in range(13, s.x.shape[0]):
                    s.x[j] = 0.0
                for j in range(s.u.shape[0]):
                    s.u[j] = 0.0
            if (k + 1) % ld_every == 0:
                thrust_sp[i] = _autopilot_checks(t[i], s, a, apc[i], ground[i], thrust_sp[i])


class Fleet:
    """N plants as arrays (see the module docstring).

    Parameters
    ----------
    vehicles : sequence of SimVehicle
        Set up and armed, all with the same physics step and rotor count; their state is copied
        (the objects are not advanced).
    n_ticks : int
        How many times :meth:`sample` will be called (the estimate's draws are made for them).
    duration_s : float
        Longest plant time that will be reached [s] (the IMU draws are made for it).
    """

    def __init__(self, vehicles, n_ticks: int, duration_s: float) -> None:
        vs = list(vehicles)
        if not vs:
            raise ValueError("a fleet needs at least one vehicle")
        v0 = vs[0]
        self.n = len(vs)
        self.dt_s = v0.dt_s
        for v in vs:
            if v.dt_s != self.dt_s or v.airframe.n_rotors != v0.airframe.n_rotors:
                raise ValueError("fleet vehicles must share the physics step and rotor count")
            if not v.armed or v._law is not None or v._rate_mode or v._arming_until > v._t_s:
                raise ValueError("fleet vehicles must be armed, in attitude mode, past arming, "
                                 "without an injected attitude law")
            est = v.estimator
            if est is not None and (est._has_wander or est._has_bias or est._inertial is not None):
                raise ValueError("fleet: the reporting model's wander, velocity bias and inertial "
                                 "error are not supported")
            if v.autopilot != "px4" or v.climb_rate_control:
                raise ValueError(f"fleet: only PX4's land detector and crash reaction without climb-rate "
                                 f"control are batched (got autopilot {v.autopilot!r}, climb-rate control "
                                 f"{v.climb_rate_control})")
            if v._ld_every != v0._ld_every:
                raise ValueError("fleet vehicles must share the land detector's period")
        n = self.n
        self.recs = np.concatenate([v._rec for v in vs])
        self.cfgs = np.concatenate([v._cfg for v in vs])
        for i, v in enumerate(vs):
            # the gains a first step would read (SimVehicle reads them lazily)
            self.cfgs[i]["gains"][:] = v.rate_ctrl.gains()
            self.cfgs[i]["thr_mdl_fac"] = v.params.get("THR_MDL_FAC", 0.0)
        self.ground = np.array([v._ground for v in vs], dtype=np.bool_)
        self.t_s = np.array([v._t_s for v in vs])
        self.k = np.array([v._k for v in vs], dtype=np.int64)
        self.thrust_sp = np.array([v._thrust_sp for v in vs])
        self.q_sp = np.array([v._q_sp for v in vs])
        p = [v.params for v in vs]
        d2r = math.pi / 180.0
        self.att = np.array([[q["MC_ROLL_P"], q["MC_PITCH_P"], q["MC_YAW_P"], q["MC_YAW_WEIGHT"],
                              q["MC_ROLLRATE_MAX"] * d2r, q["MC_PITCHRATE_MAX"] * d2r,
                              q["MC_YAWRATE_MAX"] * d2r] for q in p])
        self.rate_every = v0._rate_every
        self.att_every = v0._att_every
        if any(v._rate_every != self.rate_every or v._att_every != self.att_every for v in vs):
            raise ValueError("fleet vehicles must share the rate and attitude loop periods")
        self.ld_every = v0._ld_every
        # the vehicle's, its land detector's and its crash reaction's state, and their parameters
        self.ap = np.zeros((n, N_AP))
        self.apc = np.zeros((n, N_APC))
        for i, v in enumerate(vs):
            ld, cr = v.land_detector, v.crash_reaction
            self.ap[i] = _ap_row(v, ld, cr)
            p = cr._p
            lim_r, lim_p = p("FD_FAIL_R", 60.0), p("FD_FAIL_P", 60.0)
            c = self.apc[i]
            c[C_LIM_R], c[C_LIM_R_RAD], c[C_LIM_P], c[C_LIM_P_RAD] = lim_r, math.radians(lim_r), lim_p, math.radians(lim_p)
            c[C_TTRI] = min(p("FD_FAIL_R_TTRI", 0.3), p("FD_FAIL_P_TTRI", 0.3))
            c[C_LKDOWN_TKO], c[C_KILL_DISARM] = p("COM_LKDOWN_TKO", 3.0), p("COM_KILL_DISARM", 5.0)
            c[C_FLIGHTTERM] = float(int(p("CBRK_FLIGHTTERM", FLIGHTTERM_BREAKER)) != FLIGHTTERM_BREAKER)
            c[C_THR], c[C_TRIG] = ld.takeoff_threshold(False), ld._p("LNDMC_TRIG_TIME", 1.0)
        # external input rows, cut to the duration (the same branch of row_into is taken)
        rows, grids, interp, calm = [], [], [], []
        for v in vs:
            env = v.env
            if env.calm or env._rows is None:
                rows.append(np.zeros((1, 9)))
                grids.append(1.0)
                interp.append(False)
                calm.append(True)
                continue
            m = min(len(env._rows), int(math.ceil(duration_s / env._grid_s)) + 3)
            rows.append(env._rows[:m] if m < len(env._rows) else env._rows)
            grids.append(env._grid_s)
            interp.append(env._table is not None)
            calm.append(False)
        r = max(len(x) for x in rows)
        self.ext_rows = np.zeros((n, r, 9))
        for i, x in enumerate(rows):
            self.ext_rows[i, :len(x)] = x
        self.ext_n = np.array([len(x) for x in rows], dtype=np.int64)
        self.ext_grid = np.array(grids)
        self.ext_interp = np.array(interp, dtype=np.bool_)
        self.calm = np.array(calm, dtype=np.bool_)
        # gyro draws: the rest of the current block, then fresh blocks as _substep draws them
        periods = int(math.ceil(duration_s / (self.dt_s * self.rate_every))) + 2
        self.noisy = np.array([v._gyro_noisy for v in vs], dtype=np.bool_)
        self.gyro = np.zeros((n, periods, 3))
        for i, v in enumerate(vs):
            if not v._gyro_noisy:
                continue
            rest = v._gyro_block[v._gyro_i:]
            blocks = [rest]
            have = len(rest)
            rng = v._imu_rng
            while have < periods:
                b = rng.standard_normal((_GYRO_BLOCK, 3))
                blocks.append(b)
                have += len(b)
            self.gyro[i] = np.concatenate(blocks)[:periods]
        self.gyro_i = np.zeros(n, dtype=np.int64)
        # reporting model
        n_hist = max((v.estimator._n_hist for v in vs if v.estimator is not None), default=2)
        self.est_on = np.array([v.estimator is not None for v in vs], dtype=np.bool_)
        self.hist = np.zeros((n, n_hist, 13))
        self.lag = np.zeros(n, dtype=np.int64)
        self.rate_hz = np.ones(n)
        self.est_tick = np.full(n, -1, dtype=np.int64)
        self.est_t_tick = np.zeros(n)
        self.gd_on = np.zeros(n, dtype=np.bool_)
        self.gd = np.zeros((n, 3, 3))
        self.gd_cfg = np.ones((n, 10))
        self.gd_normals = np.zeros((n, n_ticks + 1, 3))
        self.gd_i = np.zeros(n, dtype=np.int64)
        self.std = np.zeros((n, 3, 3))
        self.normals = np.zeros((n, n_ticks + 1, 15))
        self.draw_i = np.zeros(n, dtype=np.int64)
        for i, v in enumerate(vs):
            est = v.estimator
            if est is None:
                continue
            if est._n_hist != n_hist:
                raise ValueError("fleet vehicles must share the truth history length")
            self.hist[i] = est._hist
            self.lag[i] = est._lag
            self.rate_hz[i] = est.model.rate_hz
            self.est_tick[i] = est._tick
            self.est_t_tick[i] = est._t_tick
            if est._has_ground:
                m = est.model
                self.gd_on[i] = True
                self.gd[i] = (est._gv, est._gp, est._gt)
                self.gd_cfg[i] = (*est._gv_std, m.ground_vel_drift_tau_s, m.ground_pos_tau_s,
                                  *m.ground_drift_release_tau_s, m.ground_tilt_vel_m_s,
                                  m.ground_tilt_vel_tau_s)
                self.gd_normals[i] = est._ground_rng.standard_normal((n_ticks + 1, 3))
            self.std[i] = (est._pos_std, est._vel_std, est._att_std)
            self.normals[i] = est._rng.standard_normal((n_ticks + 1, 15))
            if est._cached is not None:
                raise ValueError("fleet: build it before the first reported sample")
        self._out = np.zeros((n, 13))

    def set_attitude_targets(self, q_ned_frd_wxyz: np.ndarray, thrust_norm: np.ndarray,
                             valid: np.ndarray) -> None:
        """Setpoints of every vehicle (``SimVehicle.set_attitude_target`` where ``valid``).

        Parameters
        ----------
        q_ned_frd_wxyz : ndarray (N, 4)
            Attitude setpoints, body FRD -> NED.
        thrust_norm : ndarray (N,)
            Collective thrust [0, 1].
        valid : ndarray (N,) of bool
            Vehicles whose setpoint is sent (the others keep theirs).
        """
        _set_targets(q_ned_frd_wxyz, thrust_norm, valid, self.q_sp, self.thrust_sp)

    def advance(self, n_steps: int) -> None:
        """Advance every vehicle by ``n_steps`` physics steps."""
        _advance(self.recs, self.cfgs, self.ground, self.t_s, self.k, self.thrust_sp, self.q_sp,
                 self.att, self.rate_every, self.att_every, self.ld_every, self.ap, self.apc,
                 self.ext_rows, self.ext_n, self.ext_grid, self.ext_interp, self.calm, self.gyro,
                 self.gyro_i, self.noisy, self.hist, self.est_on, self.dt_s, int(n_steps))

    def sample(self) -> np.ndarray:
        """What every vehicle reports now: (N, 13) position NED [m], velocity NED [m/s],
        q FRD -> NED, body rate FRD [rad/s] (``SimVehicle.reported``)."""
        x = self.recs["x"]
        _sample(self.t_s, self.k, self.hist, self.lag, self.rate_hz, self.dt_s, self.est_tick,
                self.est_t_tick, self.normals, self.draw_i, self.std, self.est_on, x,
                self.recs["gyro_out"], self.noisy, self.ap, self.ground, self.gd_on, self.gd,
                self.gd_cfg, self.gd_normals, self.gd_i, self._out)
        return self._out

    @property
    def armed(self) -> np.ndarray:
        """(N,) of bool: armed (the crash reaction may disarm)."""
        return self.ap[:, ARMED] != 0.0

    @property
    def crashed(self) -> np.ndarray:
        """(N,) of bool: tipped over with thrust, rotors stopped for good (``SimVehicle.crashed``)."""
        return self.ap[:, CRASHED] != 0.0

    @property
    def crash_t_s(self) -> np.ndarray:
        """(N,) plant time of the crash [s] (NaN: none)."""
        return self.ap[:, CRASH_T].copy()

    @property
    def landed(self) -> np.ndarray:
        """(N,) of bool: the land detector's state (``SimVehicle.landed``)."""
        return self.ap[:, LD_LANDED] != 0.0

    @property
    def truth(self) -> np.ndarray:
        """True state vectors (N, 17): position NED, velocity NED, q, rate FRD, rotor thrusts."""
        return self.recs["x"]


def _ap_row(v, ld, cr) -> np.ndarray:
    """Row of :attr:`Fleet.ap` from a vehicle, its land detector and its crash reaction."""
    row = np.zeros(N_AP)
    row[ARMED], row[CRASHED], row[CRASH_T] = v.armed, v.crashed, v.crash_t_s
    row[MOTORS_OFF], row[THRUST_OUT], row[LANDED] = v._motors_off, v._thrust_out, v._landed
    row[LD_LANDED], row[LD_AIRBORNE], row[LD_T_TAKEOFF] = ld.landed, ld.airborne, ld.t_takeoff_s
    row[LD_CONTACT_SINCE], row[LD_LOW_SINCE] = ld._contact_since, ld._low_since
    row[LD_ARMED], row[LD_CAN_TAKE_OFF] = ld._armed, ld._can_take_off
    row[CR_LOCKDOWN], row[CR_TERMINATED] = cr.lockdown, cr.terminated
    row[CR_BAD_SINCE], row[CR_LOCKDOWN_T] = cr._bad_since, cr._lockdown_t
    return row


@kernel
def _set_targets(q, thrust, valid, q_sp, thrust_sp):
    for i in range(q.shape[0]):
        if not valid[i]:
            continue
        ok = math.isfinite(thrust[i])
        for j in range(4):
            ok = ok and math.isfinite(q[i, j])
        if not ok:
            continue
        v = q[i]
        nrm = math.sqrt(np.dot(v, v))
        if not nrm >= 1e-9:
            continue
        if v[0] < 0:
            nrm = -nrm
        for j in range(4):
            q_sp[i, j] = v[j] / nrm
        thrust_sp[i] = min(max(thrust[i], 0.0), 1.0)
