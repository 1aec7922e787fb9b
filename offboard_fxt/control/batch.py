"""The control step for N vehicles at once: arrays in, setpoints out, the same kernels.

:class:`BatchStep` holds N :class:`~offboard_fxt.control.step.ControlStep` s' worth of state as
(N, ...) arrays and runs one compiled loop per tick over the vehicles. The law is not written
again: each vehicle's tick calls the kernels :class:`ControlStep` calls
(:func:`~offboard_fxt.control.functions.position_law` with eq (3),
:func:`~offboard_fxt.control.functions.observer_advance`, the PX4 cascade's
:func:`~offboard_fxt.control.baselines.pid.pid_step`, the geometric law's
:func:`~offboard_fxt.control.baselines.geometric.geometric_force`); what is spelled out here is
the per-tick bookkeeping of the objects around them (the motor lag's mean applied thrust, the
fused velocity, the observer's applied acceleration, eq (3)'s angles to a quaternion, the
thrust model), each a few lines that ``tests/control/test_batch.py`` holds equal to the
objects' to 1e-9 on the same inputs (in practice bit for bit).

Supported (everything else raises ``ValueError`` at construction): the sliding-mode laws with
``LoopOptions`` using the motor lag and a raw or fused velocity (no prediction, feed-forward
lead, rate limits or filtered velocity), PX4's PID, the geometric law with or without the
observer; a ``ControlStep`` without lift-off gate, start-up blend or rate feed-forward, with a
thrust model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from offboard_fxt._jit import njit
from offboard_fxt.control.baselines.geometric import GeometricPositionController, geometric_force
from offboard_fxt.control.baselines.pid import (
    PidPositionController,
    pid_gain_vector,
    pid_step,
    thrust_yaw_to_rotmat,
)
from offboard_fxt.control.config import LoopOptions
from offboard_fxt.control.controllers import SlidingModePositionController
from offboard_fxt.control.functions import KIND_BY_NAME, gains_array, observer_advance, position_law
from offboard_fxt.control.observer import MAX_SUB_DT_S
from offboard_fxt.control.step import ControlStep

FAMILY_SLIDING = 0
FAMILY_PID = 1
FAMILY_GEOMETRIC = 2


@njit(cache=True)
def _zb(q):
    """Body z axis in the world frame (third column of ``frames.quat_to_rotmat``)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)


@njit(cache=True)
def euler_to_quat(roll, pitch, yaw, out):
    """``frames.euler_zyx_to_quat`` into ``out`` (4)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    out[0] = cr * cp * cy + sr * sp * sy
    out[1] = sr * cp * cy - cr * sp * sy
    out[2] = cr * sp * cy + sr * cp * sy
    out[3] = cr * cp * sy - sr * sp * cy


@njit(cache=True)
def rotmat_to_quat(R, out):
    """``frames.rotmat_to_quat`` (Shepperd's method, then ``quat_normalize``) into ``out`` (4)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        out[0], out[1], out[2], out[3] = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        out[0], out[1], out[2], out[3] = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        out[0], out[1], out[2], out[3] = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        out[0], out[1], out[2], out[3] = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    n = math.sqrt(np.dot(out, out))
    if out[0] < 0:
        n = -n
    for j in range(4):
        out[j] = out[j] / n


@njit(cache=True)
def _observe(i, dt, vel, thrust, m, grav, zb_now, zb_prev, xi, khat, dhat, v_prev, op, rp, freeze):
    """``AdaptiveObserver.update`` with the applied acceleration of ``base.applied_accel_enu_m_s2``."""
    a = np.empty(3)
    for j in range(3):
        a[j] = (thrust / m) * (0.5 * (zb_now[j] + zb_prev[i, j]))
    a[2] -= grav
    v = vel.copy()
    if observer_advance(xi[i], khat[i], v_prev[i], v, a, dt, MAX_SUB_DT_S, op[i], dhat[i], rp[i], freeze):
        for j in range(3):
            v_prev[i, j] = v[j]


@njit(cache=True)
def _thrust_model(i, thrust, tm, out_norm, out_n, clamped):
    """``ThrustModel.to_normalized`` then ``to_newton``: ``tm`` (N, 4) = hover force [N], hover
    thrust, thr_min, thr_max."""
    hover_n, hover, lo, hi = tm[i, 0], tm[i, 1], tm[i, 2], tm[i, 3]
    if not math.isfinite(thrust):
        u, c = lo, True
    else:
        u = thrust / hover_n * hover
        c = False
        if u < lo:
            u, c = lo, True
        elif u > hi:
            u, c = hi, True
    out_norm[i] = u
    out_n[i] = u / hover * hover_n
    clamped[i] = c


@njit(cache=True)
def _batch_step(family, kind, t, pos, vel, q, rpos, rvel, racc, ryaw, active,
                gains, lim, mass, grav, op, rp, freeze_sat, use_obs, tm, lag_tau, fused, fuse_tau,
                started, t_prev, thrust_prev, zb_prev, lag_t, lag_a, lag_c, vf_on, vf_t, vf_p, vf_b,
                vf_out, sat_prev, xi, khat, dhat, v_prev, pid_st,
                q_out, thrust_norm, thrust_n, thrust_cmd, saturated, valid):
    n = t.shape[0]
    u = np.empty(3)
    s = np.empty(3)
    e = np.empty(3)
    de = np.empty(3)
    zb_now = np.empty(3)
    vloop = np.empty(3)
    R = np.empty((3, 3))
    gout = np.empty(5)
    pout = np.zeros(8)
    clamped = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if not active[i]:
            continue
        tot = t[i] + ryaw[i]
        for j in range(3):
            tot += pos[i, j] + vel[i, j] + rpos[i, j] + rvel[i, j] + racc[i, j]
        for j in range(4):
            tot += q[i, j]
        valid[i] = False
        if not math.isfinite(tot):
            continue
        zx, zy, zz = _zb(q[i])
        zb_now[0], zb_now[1], zb_now[2] = zx, zy, zz
        if not started[i]:
            # ControlStep.reset -> the controller's reset
            started[i] = True
            t_prev[i] = t[i]
            thrust_prev[i] = mass[i] * grav[i]
            for j in range(3):
                zb_prev[i, j] = zb_now[j]
            lag_t[i] = t[i]
            lag_a[i] = thrust_prev[i]
            lag_c[i] = thrust_prev[i]
            vf_on[i] = False
            sat_prev[i] = False
            for j in range(3):
                xi[i, j] = vel[i, j]
                v_prev[i, j] = vel[i, j]
                khat[i, j] = op[i, 5]
                dhat[i, j] = 0.0
            for j in range(10):
                pid_st[i, j] = 0.0
            for j in range(3):
                pid_st[i, 3 + j] = vel[i, j]
            pid_st[i, 9] = 1.0
        fam = family[i]
        if fam == FAMILY_PID:
            dt = max(t[i] - t_prev[i], 0.0)
            pid_step(gains[i], pid_st[i], pos[i], vel[i], rpos[i], rvel[i], racc[i], dt, grav[i], pout)
            t_prev[i] = t[i]
            thr_sp = pout[0:3]
            tn = math.sqrt(np.dot(thr_sp, thr_sp))
            rotmat_to_quat(thrust_yaw_to_rotmat(thr_sp, ryaw[i]), q_out[i])
            g = gains[i]
            thrust = tn * (mass[i] * grav[i] / g[14])
            sat = pout[6] > 0.5 or pout[7] > 0.5 or tn >= g[13] - 1e-12 or tn <= g[12] + 1e-12
        elif fam == FAMILY_GEOMETRIC:
            dt = max(0.0, t[i] - t_prev[i])
            if use_obs[i]:
                _observe(i, dt, vel[i], thrust_prev[i], mass[i], grav[i], zb_now, zb_prev, xi, khat,
                         dhat, v_prev, op, rp, False)
            for j in range(3):
                e[j] = pos[i, j] - rpos[i, j]
                de[j] = vel[i, j] - rvel[i, j]
            g = gains[i]
            geometric_force(mass[i], grav[i], g[0], g[1], e, de, racc[i], dhat[i], use_obs[i],
                            g[2] > 0.5, zb_now, lim[i, 1], lim[i, 0], lim[i, 2], lim[i, 3], ryaw[i],
                            R, gout)
            thrust = gout[0]
            sat = gout[4] > 0.5
            rotmat_to_quat(R, q_out[i])
            t_prev[i] = t[i]
            for j in range(3):
                zb_prev[i, j] = zb_now[j]
            thrust_prev[i] = thrust
        else:
            # SlidingModePositionController._update_loop (motor lag, raw or fused velocity)
            for j in range(3):
                vloop[j] = vel[i, j]
            if fused[i]:
                if not vf_on[i]:
                    vf_on[i] = True
                    vf_t[i] = t[i]
                    for j in range(3):
                        vf_p[i, j] = pos[i, j]
                        vf_b[i, j] = 0.0
                        vf_out[i, j] = vel[i, j]
                elif t[i] > vf_t[i]:
                    dtf = t[i] - vf_t[i]
                    kf = 1.0 - math.exp(-dtf / fuse_tau[i])
                    for j in range(3):
                        rate = (pos[i, j] - vf_p[i, j]) / dtf
                        vf_b[i, j] = vf_b[i, j] + kf * ((vel[i, j] - rate) - vf_b[i, j])
                        vf_out[i, j] = vel[i, j] - vf_b[i, j]
                        vf_p[i, j] = pos[i, j]
                    vf_t[i] = t[i]
                for j in range(3):
                    vloop[j] = vf_out[i, j]
            dt = max(0.0, t[i] - t_prev[i])
            if dt > 0:
                # ThrustLag.advance over one piece: the last command since the last state
                h = t[i] - lag_t[i]
                tc = lag_c[i]
                a0 = lag_a[i]
                if h <= 0.0:
                    mean = a0
                else:
                    tau = lag_tau[i]
                    if tau <= 0.0:
                        a1, integ = tc, tc * h
                    else:
                        ex = math.exp(-h / tau)
                        a1, integ = tc + (a0 - tc) * ex, tc * h + (a0 - tc) * tau * (1.0 - ex)
                    mean = (0.0 + integ) / h
                    lag_a[i] = a1
                    lag_t[i] = t[i]
            else:
                mean = lag_a[i]
            if use_obs[i]:
                _observe(i, dt, vloop, mean, mass[i], grav[i], zb_now, zb_prev, xi, khat, dhat,
                         v_prev, op, rp, sat_prev[i] and freeze_sat[i])
            for j in range(3):
                e[j] = pos[i, j] - rpos[i, j]
                de[j] = vloop[j] - rvel[i, j]
            thrust, phi, theta, sat = position_law(kind[i], gains[i], lim[i], mass[i], grav[i], e, de,
                                                   racc[i], ryaw[i], dhat[i], u, s)
            if not (math.isfinite(thrust) and math.isfinite(phi) and math.isfinite(theta)):
                continue
            euler_to_quat(phi, theta, ryaw[i], q_out[i])
            lag_c[i] = thrust
            t_prev[i] = t[i]
            for j in range(3):
                zb_prev[i, j] = zb_now[j]
            thrust_prev[i] = thrust
            sat_prev[i] = sat
        tq = thrust + q_out[i, 0] + q_out[i, 1] + q_out[i, 2] + q_out[i, 3]
        if not math.isfinite(tq):
            continue
        valid[i] = True
        thrust_cmd[i] = thrust
        _thrust_model(i, thrust, tm, thrust_norm, thrust_n, clamped)
        saturated[i] = sat or clamped[i]


class BatchStep:
    """N control steps as arrays (see the module docstring).

    Parameters
    ----------
    steps : sequence of ControlStep
        Fresh steps (not started), one per vehicle, each of a supported kind; their controllers'
        configuration is read, their objects are not used again.
    """

    def __init__(self, steps: Sequence[ControlStep]) -> None:
        steps = list(steps)
        n = self.n = len(steps)
        if n == 0:
            raise ValueError("a batch needs at least one step")
        self.family = np.zeros(n, dtype=np.int64)
        self.kind = np.zeros(n, dtype=np.int64)
        self.gains = np.zeros((n, 17))
        self.lim = np.zeros((n, 5))
        self.mass = np.zeros(n)
        self.grav = np.zeros(n)
        self.op = np.zeros((n, 6))
        self.rp = np.zeros((n, 3))
        self.freeze_sat = np.zeros(n, dtype=np.bool_)
        self.use_obs = np.zeros(n, dtype=np.bool_)
        self.tm = np.zeros((n, 4))
        self.lag_tau = np.zeros(n)
        self.fused = np.zeros(n, dtype=np.bool_)
        self.fuse_tau = np.ones(n)
        for i, st in enumerate(steps):
            self._configure(i, st)
        z = lambda *shape: np.zeros((n, *shape))  # noqa: E731
        self.started = np.zeros(n, dtype=np.bool_)
        self.t_prev, self.thrust_prev, self.zb_prev = z(), z(), z(3)
        self.lag_t, self.lag_a, self.lag_c = z(), z(), z()
        self.vf_on = np.zeros(n, dtype=np.bool_)
        self.vf_t, self.vf_p, self.vf_b, self.vf_out = z(), z(3), z(3), z(3)
        self.sat_prev = np.zeros(n, dtype=np.bool_)
        self.xi, self.khat, self.dhat, self.v_prev = z(3), z(3), z(3), z(3)
        self.pid_st = z(10)
        self.q_wxyz = z(4)
        self.q_wxyz[:, 0] = 1.0
        self.thrust_norm, self.thrust_n, self.thrust_cmd_n = z(), z(), z()
        self.saturated = np.zeros(n, dtype=np.bool_)
        self.valid = np.zeros(n, dtype=np.bool_)

    def _configure(self, i: int, st: ControlStep) -> None:
        cfg = st.config
        if cfg.liftoff is not None or cfg.startup is not None or cfg.landing is not None or cfg.rate_feedforward:
            raise ValueError("batch step: lift-off gate, start-up blend, landing approach and rate feed-forward "
                             "are not supported")
        if st.started:
            raise ValueError("batch step: the steps must be fresh (not started)")
        tm = st.thrust
        if tm is None:
            raise ValueError("batch step: a thrust model is required")
        self.tm[i] = (tm.hover_force_n, tm.hover_thrust, tm.thr_min, tm.thr_max)
        c = st.controller
        self.mass[i], self.grav[i] = c.mass_kg, c.g_m_s2
        obs = getattr(c, "observer", None)
        if obs is not None:
            self.op[i] = obs._op
            self.rp[i] = obs._rp
            self.freeze_sat[i] = obs.params.freeze_when_saturated
        if isinstance(c, SlidingModePositionController):
            loop = c.loop
            ok = LoopOptions(thrust_lag_s=loop.thrust_lag_s, velocity=loop.velocity,
                             velocity_cutoff_hz=loop.velocity_cutoff_hz,
                             velocity_fuse_tau_s=loop.velocity_fuse_tau_s,
                             attitude_tau_s=loop.attitude_tau_s)
            if loop != ok or loop.velocity == "filtered" or loop.ideal:
                raise ValueError("batch step: the sliding-mode laws are supported with the motor "
                                 "lag and a raw or fused velocity only (not the ideal loop)")
            self.family[i] = FAMILY_SLIDING
            self.kind[i] = KIND_BY_NAME[c.name]
            self.gains[i, :9] = gains_array(self.kind[i], c.gains)
            self.lim[i] = c.limits.as_array()
            self.use_obs[i] = obs is not None
            self.lag_tau[i] = loop.thrust_lag_s
            self.fused[i] = loop.velocity == "fused"
            self.fuse_tau[i] = loop.velocity_fuse_tau_s
        elif isinstance(c, PidPositionController):
            self.family[i] = FAMILY_PID
            self.gains[i] = pid_gain_vector(c.gains)
        elif isinstance(c, GeometricPositionController):
            self.family[i] = FAMILY_GEOMETRIC
            g = c.gains
            self.gains[i, :3] = (g.kx_s2, g.kv_s, 1.0 if g.project_thrust else 0.0)
            lo, hi = c._thrust_range
            self.lim[i] = (c.limits.max_tilt_rad, c.limits.uz_min_factor, lo, hi, math.inf)
            self.use_obs[i] = bool(g.use_observer) and obs is not None
        else:
            raise ValueError(f"batch step: controller {type(c).__name__} is not supported")

    def update(self, t_s, pos_enu_m, vel_enu_m_s, q_wxyz, ref_pos_enu_m, ref_vel_enu_m_s,
               ref_acc_enu_m_s2, ref_yaw_rad, active=None) -> None:
        """One tick of every vehicle (``ControlStep.update`` each); results in the attributes
        ``q_wxyz`` (N, 4) body FLU -> world ENU, ``thrust_norm`` (N,), ``thrust_n`` (N,) [N]
        sent, ``thrust_cmd_n`` (N,) [N] before the thrust model, ``saturated``, ``valid``.

        Parameters
        ----------
        t_s : ndarray (N,)
            State times [s].
        pos_enu_m, vel_enu_m_s : ndarray (N, 3)
            Measured position [m] and velocity [m/s], ENU.
        q_wxyz : ndarray (N, 4)
            Measured attitude, body FLU -> world ENU.
        ref_pos_enu_m, ref_vel_enu_m_s, ref_acc_enu_m_s2 : ndarray (N, 3)
            Reference [m], [m/s], [m/s^2].
        ref_yaw_rad : ndarray (N,)
            Reference yaw [rad].
        active : ndarray (N,) of bool, optional
            Vehicles to step (default all).
        """
        n = self.n
        act = np.ones(n, dtype=np.bool_) if active is None else np.asarray(active, dtype=np.bool_)

        def f(a, *shape):
            if isinstance(a, np.ndarray) and a.shape == (n, *shape) and a.dtype == np.float64 \
                    and a.flags.c_contiguous:
                return a
            return np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), (n, *shape)))
        _batch_step(self.family, self.kind, f(t_s), f(pos_enu_m, 3), f(vel_enu_m_s, 3), f(q_wxyz, 4),
                    f(ref_pos_enu_m, 3), f(ref_vel_enu_m_s, 3), f(ref_acc_enu_m_s2, 3), f(ref_yaw_rad),
                    act, self.gains, self.lim, self.mass, self.grav, self.op, self.rp, self.freeze_sat,
                    self.use_obs, self.tm, self.lag_tau, self.fused, self.fuse_tau, self.started,
                    self.t_prev, self.thrust_prev, self.zb_prev, self.lag_t, self.lag_a, self.lag_c,
                    self.vf_on, self.vf_t, self.vf_p, self.vf_b, self.vf_out, self.sat_prev, self.xi,
                    self.khat, self.dhat, self.v_prev, self.pid_st, self.q_wxyz, self.thrust_norm,
                    self.thrust_n, self.thrust_cmd_n, self.saturated, self.valid)
