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

Supported: attitude setpoints (no rate setpoints, no injected attitude law), no arming delay,
no parameter change after the fleet is built; the reporting model's white noise and delay (not
its wander and velocity bias, which :class:`Fleet` refuses).
"""

from __future__ import annotations

import math

import numpy as np

from sitl_plant._kernels import attitude_rate_setpoint, run_period
from sitl_plant._numba_cache import kernel

_GYRO_BLOCK = 4096


@kernel
def _sample(t, k_now, hist, lag, rate_hz, dt, est_tick, normals, draw_i, std, est_on, x, gyro_out,
            noisy, out):
    """Reported state of every vehicle into ``out`` (N, 13): position, velocity NED, q, rate."""
    n_hist = hist.shape[1]
    for i in range(t.shape[0]):
        if est_on[i]:
            tick = int(math.floor(t[i] * rate_hz[i] + 1e-6))
            if tick != est_tick[i]:
                est_tick[i] = tick
                nz = normals[i, draw_i[i]]
                draw_i[i] += 1
                t_tick = tick / rate_hz[i]
                k_tick = int(round(t_tick / dt))
                k = min(k_now[i], k_tick) - lag[i]
                k = max(k, k_now[i] - n_hist + 1, 0)
                h = hist[i, k % n_hist]
                for j in range(3):
                    out[i, j] = (h[j] + 0.0) + std[i, 0, j] * nz[6 + j]
                    out[i, 3 + j] = (h[3 + j] + 0.0) + std[i, 1, j] * nz[9 + j]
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
            out[i, 10 + j] = gyro_out[i, j] if noisy[i] else x[i, 10 + j]


@kernel
def _advance(recs, cfgs, ground, t, k_now, thrust_sp, q_sp, att, rate_every, att_every, landed_below,
             ext_rows, ext_n, ext_grid, ext_interp, calm, gyro, gyro_i, noisy, hist, est_on, dt, n_steps):
    """``n_steps`` physics steps of every vehicle (``SimVehicle._substep``, armed, attitude mode)."""
    ext = np.zeros((1, 9))
    no_hist = np.zeros((1, 13))
    rate_sp = np.empty(3)
    for i in range(t.shape[0]):
        rec = recs[i:i + 1]
        cfg = cfgs[i:i + 1]
        s = rec[0]
        for _ in range(n_steps):
            k = k_now[i]
            control = k % rate_every == 0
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
            landed = ground[i] and thrust < landed_below[i]
            if control and noisy[i]:
                g = gyro_i[i]
                for j in range(3):
                    s.gyro_z[j] = gyro[i, g, j]
                gyro_i[i] = g + 1
            if est_on[i]:
                ground[i] = run_period(rec, cfg, ground[i], thrust, False, control, landed, 1, ext,
                                       hist[i], k)
            else:
                ground[i] = run_period(rec, cfg, ground[i], thrust, False, control, landed, 1, ext,
                                       no_hist, -1)
            k_now[i] = k + 1
            t[i] += dt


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
            if est is not None and (est._has_wander or est._has_bias):
                raise ValueError("fleet: the reporting model's wander and velocity bias are not supported")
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
        self.landed_below = np.array([0.9 * v.airframe.hover_thrust for v in vs])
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
                 self.att, self.rate_every, self.att_every, self.landed_below, self.ext_rows,
                 self.ext_n, self.ext_grid, self.ext_interp, self.calm, self.gyro, self.gyro_i,
                 self.noisy, self.hist, self.est_on, self.dt_s, int(n_steps))

    def sample(self) -> np.ndarray:
        """What every vehicle reports now: (N, 13) position NED [m], velocity NED [m/s],
        q FRD -> NED, body rate FRD [rad/s] (``SimVehicle.reported``)."""
        x = self.recs["x"]
        _sample(self.t_s, self.k, self.hist, self.lag, self.rate_hz, self.dt_s, self.est_tick,
                self.normals, self.draw_i, self.std, self.est_on, x, self.recs["gyro_out"],
                self.noisy, self._out)
        return self._out

    @property
    def truth(self) -> np.ndarray:
        """True state vectors (N, 17): position NED, velocity NED, q, rate FRD, rotor thrusts."""
        return self.recs["x"]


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
