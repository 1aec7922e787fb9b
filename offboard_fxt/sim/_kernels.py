"""Compiled right-hand sides and RK4 loops of the paper's 6-DOF model (control-law.md sections 2,
3, 12) with the attitude loop inside.

State layout (the 28 states of section 12, reordered so the discrete simulator shares the first
22)::

    0:3 p [m]   3:6 v [m/s]   6:9 (phi, theta, psi) [rad]   9:12 their rates [rad/s]
    12:15 xi (attitude observer)   15:18 khat (attitude observer)
    18 phi_r  19 phi_r'  20 theta_r  21 theta_r'          (command filter)
    22:25 xi (position observer)   25:28 khat (position observer)   (continuous mode only)

Plant parameters ``pp``: ``(m, g, Ix, Iy, Iz, wf, zf, Kx, Ky, Kz, Kphi, Ktheta, Kpsi)``.
"""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt._jit import njit
from offboard_fxt.control.attitude import attitude_torques
from offboard_fxt.control.functions import (
    command_filter_rhs,
    observer_rhs,
    position_law,
)

# Record columns (one row per recorded step).
COLUMNS: list[tuple[str, int]] = [
    ("t", 1), ("pos", 3), ("vel", 3), ("euler", 3), ("rates", 3), ("ref_pos", 3), ("ref_vel", 3),
    ("att_ref", 3), ("err_pos", 3), ("err_att", 3), ("dhat", 6), ("d", 6), ("sliding", 6),
    ("U", 3), ("thrust", 1), ("tau", 3), ("att_cmd", 2), ("saturated", 1),
]
COL: dict[str, slice] = {}
_i = 0
for _name, _w in COLUMNS:
    COL[_name] = slice(_i, _i + _w)
    _i += _w
NCOL = _i

C_T = COL["t"].start
C_POS = COL["pos"].start
C_VEL = COL["vel"].start
C_EUL = COL["euler"].start
C_RATES = COL["rates"].start
C_REFP = COL["ref_pos"].start
C_REFV = COL["ref_vel"].start
C_ATTREF = COL["att_ref"].start
C_EPOS = COL["err_pos"].start
C_EATT = COL["err_att"].start
C_DHAT = COL["dhat"].start
C_D = COL["d"].start
C_S = COL["sliding"].start
C_U = COL["U"].start
C_THR = COL["thrust"].start
C_TAU = COL["tau"].start
C_ATTCMD = COL["att_cmd"].start
C_SAT = COL["saturated"].start

# aux vector written by the right-hand sides at the first RK4 stage (same offsets as a row).
NAUX = NCOL
NWS_INNER = 30
"""Scratch floats used by :func:`inner_rhs`; :func:`full_rhs` uses 21 more after them."""
NWS = NWS_INNER + 21


@njit(cache=True)
def disturbance_at(t, dvals, ddt, out):
    """Linear interpolation of a disturbance table (same rule as ``DisturbanceTable``)."""
    x = max(t, 0.0) / ddt
    k = int(x)
    n = dvals.shape[0]
    if k >= n - 1:
        for i in range(6):
            out[i] = dvals[n - 1, i]
        return
    f = x - k
    for i in range(6):
        out[i] = (1.0 - f) * dvals[k, i] + f * dvals[k + 1, i]


@njit(cache=True)
def spiral_reference(t, rp, pos, vel, acc):
    """Cylindrical spiral of section 13: ``(r cos wt + xc, r sin wt + yc, z0 + climb t)``.

    ``rp = (radius_m, omega_rad_s, z0_m, climb_m_s, yaw_rad, xc_m, yc_m)``.
    """
    r, w = rp[0], rp[1]
    c, s = math.cos(w * t), math.sin(w * t)
    pos[0] = r * c + rp[5]
    pos[1] = r * s + rp[6]
    pos[2] = rp[2] + rp[3] * t
    vel[0] = -r * w * s
    vel[1] = r * w * c
    vel[2] = rp[3]
    acc[0] = -r * w * w * c
    acc[1] = -r * w * w * s
    acc[2] = 0.0


@njit(cache=True)
def inner_rhs(x, t, u1, phi_d, theta_d, psi_d, dpsi_d, ddpsi_d, kind_a, ga, opa, pp, dvals, ddt,
              dx, aux, ws):
    """Plant + command filter + attitude observer + attitude law (states 0:22).

    Parameters
    ----------
    x : ndarray (>= 22,)
        State (layout of the module docstring).
    t : float
        Time [s].
    u1 : float
        Total thrust [N], held by the position loop.
    phi_d, theta_d : float
        Desired roll and pitch of eq (3) [rad] (command-filter inputs).
    psi_d, dpsi_d, ddpsi_d : float
        Desired yaw and its derivatives.
    kind_a : int
        Attitude law kind.
    ga : ndarray (9,)
        Attitude gains.
    opa : ndarray (6,)
        Attitude observer parameters.
    pp : ndarray (13,)
        Plant parameters.
    dvals : ndarray (K, 6)
        Disturbance table, step ``ddt``.
    dx : ndarray
        Receives the derivative of states 0:22.
    aux : ndarray (NAUX,)
        Receives the attitude-side record columns.
    ws : ndarray (>= NWS_INNER,)
        Scratch space (avoids allocating at every stage).
    """
    m, g = pp[0], pp[1]
    inertia = pp[2:5]
    wf, zf = pp[5], pp[6]
    d = ws[0:6]
    disturbance_at(t, dvals, ddt, d)
    att = x[6:9]
    rates = x[9:12]
    dhat_a = ws[6:9]
    kd_a = ws[9:12]
    for j in range(3):
        dhat_a[j], kd_a[j] = observer_rhs(rates[j] - x[12 + j], x[15 + j], opa)
    dd_phi_r = command_filter_rhs(x[18], x[19], phi_d, wf, zf)
    dd_theta_r = command_filter_rhs(x[20], x[21], theta_d, wf, zf)
    att_ref = ws[12:15]
    att_ref[0], att_ref[1], att_ref[2] = x[18], x[20], psi_d
    datt_ref = ws[15:18]
    datt_ref[0], datt_ref[1], datt_ref[2] = x[19], x[21], dpsi_d
    ddatt_ref = ws[18:21]
    ddatt_ref[0], ddatt_ref[1], ddatt_ref[2] = dd_phi_r, dd_theta_r, ddpsi_d
    fb = ws[21:24]
    tau = ws[24:27]
    s_a = ws[27:30]
    attitude_torques(kind_a, ga, att, rates, att_ref, datt_ref, ddatt_ref, dhat_a, inertia, fb,
                     tau, s_a)
    phi, theta, psi = att[0], att[1], att[2]
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    a = u1 / m
    for i in range(3):
        dx[i] = x[3 + i]
    # eq (1)
    dx[3] = a * (cph * sth * cps + sph * sps) + d[0] - pp[7] * x[3] / m
    dx[4] = a * (cph * sth * sps - sph * cps) + d[1] - pp[8] * x[4] / m
    dx[5] = a * cph * cth - g + d[2] - pp[9] * x[5] / m
    for j in range(3):
        dx[6 + j] = rates[j]
        known = fb[j] + tau[j] / inertia[j]
        # eq (2)
        dx[9 + j] = known + d[3 + j] - pp[10 + j] * rates[j] / inertia[j]
        dx[12 + j] = known + dhat_a[j]
        dx[15 + j] = kd_a[j]
    dx[18] = x[19]
    dx[19] = dd_phi_r
    dx[20] = x[21]
    dx[21] = dd_theta_r
    for j in range(3):
        aux[C_ATTREF + j] = att_ref[j]
        aux[C_EATT + j] = att[j] - att_ref[j]
        aux[C_DHAT + 3 + j] = dhat_a[j]
        aux[C_S + 3 + j] = s_a[j]
        aux[C_TAU + j] = tau[j]
    for i in range(6):
        aux[C_D + i] = d[i]


@njit(cache=True)
def _record_state(rec, row, t, x, aux, first_col):
    rec[row, C_T] = t
    for i in range(12):
        rec[row, C_POS + i] = x[i]
    for c in range(first_col, NCOL):
        rec[row, c] = aux[c]


@njit(cache=True)
def _rk4_buffers(nx):
    """Scratch of one RK4 integration of ``nx`` states: stage slopes ``k1..k4``, the stage
    state, the recorded row's auxiliaries, the other stages' (discarded) auxiliaries and the
    right-hand sides' workspace of :data:`NWS` floats."""
    return (np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx), np.zeros(NAUX),
            np.zeros(NAUX), np.zeros(NWS))


@njit(cache=True)
def rk4_stage(xt, x, h, k, nx):
    """Stage state ``xt = x + h k`` of the first ``nx`` states."""
    for i in range(nx):
        xt[i] = x[i] + h * k[i]


@njit(cache=True)
def rk4_finish(x, dt, k1, k2, k3, k4, nx):
    """Advance the first ``nx`` states by one RK4 step in place; False if one became non-finite
    (every state is still advanced)."""
    ok = True
    for i in range(nx):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if not math.isfinite(x[i]):
            ok = False
    return ok


@njit(cache=True)
def run_inner(x, k0, n, dt, u1, phi_d, theta_d, psi_d, dpsi_d, ddpsi_d, kind_a, ga, opa, pp,
              dvals, ddt, rec, every):
    """Integrate the inner model (states 0:22) over ``n`` RK4 steps with the position command
    held (zero-order hold), recording rows ``k // every`` for steps ``k % every == 0``.

    Only the attitude-side columns and the state are written; the position-loop columns are
    filled by the caller. Returns False if the state became non-finite.
    """
    nx = 22
    k1, k2, k3, k4, xt, aux, scratch, ws = _rk4_buffers(nx)
    for s in range(n):
        k = k0 + s
        t = k * dt
        inner_rhs(x, t, u1, phi_d, theta_d, psi_d, dpsi_d, ddpsi_d, kind_a, ga, opa, pp, dvals,
                  ddt, k1, aux, ws)
        if k % every == 0:
            row = k // every
            if row < rec.shape[0]:
                rec[row, C_T] = t
                for i in range(12):
                    rec[row, C_POS + i] = x[i]
                for j in range(3):
                    rec[row, C_ATTREF + j] = aux[C_ATTREF + j]
                    rec[row, C_EATT + j] = aux[C_EATT + j]
                    rec[row, C_DHAT + 3 + j] = aux[C_DHAT + 3 + j]
                    rec[row, C_S + 3 + j] = aux[C_S + 3 + j]
                    rec[row, C_TAU + j] = aux[C_TAU + j]
                for i in range(6):
                    rec[row, C_D + i] = aux[C_D + i]
        rk4_stage(xt, x, 0.5 * dt, k1, nx)
        inner_rhs(xt, t + 0.5 * dt, u1, phi_d, theta_d, psi_d, dpsi_d, ddpsi_d, kind_a, ga, opa,
                  pp, dvals, ddt, k2, scratch, ws)
        rk4_stage(xt, x, 0.5 * dt, k2, nx)
        inner_rhs(xt, t + 0.5 * dt, u1, phi_d, theta_d, psi_d, dpsi_d, ddpsi_d, kind_a, ga, opa,
                  pp, dvals, ddt, k3, scratch, ws)
        rk4_stage(xt, x, dt, k3, nx)
        inner_rhs(xt, t + dt, u1, phi_d, theta_d, psi_d, dpsi_d, ddpsi_d, kind_a, ga, opa, pp,
                  dvals, ddt, k4, scratch, ws)
        if not rk4_finish(x, dt, k1, k2, k3, k4, nx):
            return False
    return True


@njit(cache=True)
def full_rhs(x, t, kind_p, gp, opp, lim, rp, kind_a, ga, opa, pp, dvals, ddt, dx, aux, ws):
    """Continuous-time closed loop (28 states): position observer, spiral reference, position
    law, eq (3) with guards, then :func:`inner_rhs` (section 12, evaluation order 1-8).
    ``ws`` is scratch space of :data:`NWS` floats."""
    m, g = pp[0], pp[1]
    pos = x[0:3]
    vel = x[3:6]
    o = NWS_INNER
    dhat_p = ws[o:o + 3]
    kd_p = ws[o + 3:o + 6]
    for i in range(3):
        dhat_p[i], kd_p[i] = observer_rhs(vel[i] - x[22 + i], x[25 + i], opp)
    rpos = ws[o + 6:o + 9]
    rvel = ws[o + 9:o + 12]
    racc = ws[o + 12:o + 15]
    spiral_reference(t, rp, rpos, rvel, racc)
    u = ws[o + 15:o + 18]
    s_p = ws[o + 18:o + 21]
    ep = ws[0:3]
    dep = ws[3:6]
    for i in range(3):
        ep[i] = pos[i] - rpos[i]
        dep[i] = vel[i] - rvel[i]
    # ws[0:6] is reused by inner_rhs afterwards; position_law has consumed ep/dep by then.
    u1, phi_d, theta_d, sat = position_law(kind_p, gp, lim, m, g, ep, dep, racc, rp[4], dhat_p, u,
                                           s_p)
    inner_rhs(x, t, u1, phi_d, theta_d, rp[4], 0.0, 0.0, kind_a, ga, opa, pp, dvals, ddt, dx, aux,
              ws)
    for i in range(3):
        # applied thrust acceleration (F + G u of the position channels) = v' - d - drag
        applied = dx[3 + i] - aux[C_D + i] + pp[7 + i] * vel[i] / m
        dx[22 + i] = applied + dhat_p[i]
        dx[25 + i] = kd_p[i]
        aux[C_REFP + i] = rpos[i]
        aux[C_REFV + i] = rvel[i]
        aux[C_EPOS + i] = pos[i] - rpos[i]
        aux[C_DHAT + i] = dhat_p[i]
        aux[C_S + i] = s_p[i]
        aux[C_U + i] = u[i]
    aux[C_THR] = u1
    aux[C_ATTCMD] = phi_d
    aux[C_ATTCMD + 1] = theta_d
    aux[C_SAT] = 1.0 if sat else 0.0


@njit(cache=True)
def initial_attitude_command(x, kind_p, gp, lim, rp, pp):
    """``(phi_d, theta_d)`` of eq (3) at ``t = 0`` with ``dhat = 0`` (command-filter start)."""
    rpos = np.empty(3)
    rvel = np.empty(3)
    racc = np.empty(3)
    spiral_reference(0.0, rp, rpos, rvel, racc)
    u = np.empty(3)
    s = np.empty(3)
    _, phi_d, theta_d, _ = position_law(kind_p, gp, lim, pp[0], pp[1], x[0:3] - rpos,
                                        x[3:6] - rvel, racc, rp[4], np.zeros(3), u, s)
    return phi_d, theta_d


@njit(cache=True)
def run_continuous(x, k0, nsteps, dt, kind_p, gp, opp, lim, rp, kind_a, ga, opa, pp, dvals, ddt,
                   rec, every):
    """RK4 of the 28-state closed loop with the controllers evaluated at every stage.

    Integrates steps ``k0 .. k0 + nsteps - 1`` (``t = k dt``) and records every ``every``-th
    step start into ``rec``. Returns the number of steps done (``< nsteps`` if the state
    became non-finite).
    """
    nx = 28
    k1, k2, k3, k4, xt, aux, scratch, ws = _rk4_buffers(nx)
    for s in range(nsteps):
        k = k0 + s
        t = k * dt
        full_rhs(x, t, kind_p, gp, opp, lim, rp, kind_a, ga, opa, pp, dvals, ddt, k1, aux, ws)
        if k % every == 0:
            row = k // every
            if row < rec.shape[0]:
                _record_state(rec, row, t, x, aux, C_REFP)
        rk4_stage(xt, x, 0.5 * dt, k1, nx)
        full_rhs(xt, t + 0.5 * dt, kind_p, gp, opp, lim, rp, kind_a, ga, opa, pp, dvals, ddt, k2,
                 scratch, ws)
        rk4_stage(xt, x, 0.5 * dt, k2, nx)
        full_rhs(xt, t + 0.5 * dt, kind_p, gp, opp, lim, rp, kind_a, ga, opa, pp, dvals, ddt, k3,
                 scratch, ws)
        rk4_stage(xt, x, dt, k3, nx)
        full_rhs(xt, t + dt, kind_p, gp, opp, lim, rp, kind_a, ga, opa, pp, dvals, ddt, k4,
                 scratch, ws)
        if not rk4_finish(x, dt, k1, k2, k3, k4, nx):
            return s + 1
    return nsteps
