"""Many study flights at once: the flight of :mod:`offboard_fxt.flights.single` for N vehicles.

The plants are a :class:`sitl_plant.batch.Fleet` (N ``SimVehicle`` s as arrays, the plant's own
kernels and draws), the controllers a :class:`offboard_fxt.control.batch.BatchStep` (N
``ControlStep`` s as arrays, the control kernels); the tick is the single flight's: the reported
state -> the step -> the setpoint to the plant -> one control period of physics. The frame
conversions at the plant's boundary are ``frames``' formulas compiled (the same operations in
the same order), so a batch of flights reproduces the single flights bit for bit
(``tests/study/test_study.py``) at a fraction of the cost: the per-tick Python of the single path
(state objects, the step's dataclasses, 10 physics calls) becomes three compiled calls for all
N vehicles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from offboard_fxt._jit import njit
from offboard_fxt.control.batch import BatchStep
from offboard_fxt.flights.single import LOG_KEYS, study_plant, study_step
from offboard_fxt.sim._kernels import spiral_reference
from offboard_fxt.sim.scenario import PAPER_REFERENCE
from offboard_fxt.study.grid import Flight

_S = math.sqrt(0.5)


@njit(cache=True)
def _qmul(aw, ax, ay, az, bw, bx, by, bz):
    """``frames.quat_mul``."""
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


@njit(cache=True)
def _convert_q(q, out):
    """``frames.q_ned_frd_to_enu_flu`` (its own inverse: ``q_enu_flu_to_ned_frd``) into ``out``."""
    a = _qmul(0.0, _S, _S, 0.0, q[0], q[1], q[2], q[3])
    b = _qmul(a[0], a[1], a[2], a[3], 0.0, 1.0, 0.0, 0.0)
    n = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3])
    if not (math.isfinite(n) and n >= 1e-9):
        for j in range(4):
            out[j] = math.nan
        return
    for j in range(4):
        out[j] = b[j] / n
    if out[0] < 0:
        for j in range(4):
            out[j] = -out[j]


@njit(cache=True)
def _observe_states(rep, t, rp, pos, vel, q, rpos, rvel, racc):
    """Reported states (NED/FRD) to the step's inputs (ENU/FLU) and the spiral at ``t``."""
    for i in range(rep.shape[0]):
        pos[i, 0], pos[i, 1], pos[i, 2] = rep[i, 1], rep[i, 0], -rep[i, 2]
        vel[i, 0], vel[i, 1], vel[i, 2] = rep[i, 4], rep[i, 3], -rep[i, 5]
        _convert_q(rep[i, 6:10], q[i])
        spiral_reference(t[i], rp, rpos[i], rvel[i], racc[i])


@njit(cache=True)
def _record(k, truth, ground, rpos, q_out, q_ned, thrust_norm, thrust_n, saturated,
            err, thr, thr_n, axis, tilt, sat, gnd, qsp):
    """One row of every flight's log (what :func:`~offboard_fxt.flights.single.fly_single` logs)."""
    for i in range(truth.shape[0]):
        _convert_q(q_out[i], q_ned[i])
        err[i, k, 0] = truth[i, 1] - rpos[i, 0]
        err[i, k, 1] = truth[i, 0] - rpos[i, 1]
        err[i, k, 2] = -truth[i, 2] - rpos[i, 2]
        thr[i, k] = thrust_norm[i]
        thr_n[i, k] = thrust_n[i]
        w, x, y, z = q_out[i, 0], q_out[i, 1], q_out[i, 2], q_out[i, 3]
        axis[i, k, 0] = 2.0 * (x * z + w * y)
        axis[i, k, 1] = 2.0 * (y * z - w * x)
        axis[i, k, 2] = 1.0 - 2.0 * (x * x + y * y)
        # StepOutput.tilt_rad (control.step.tilt_of)
        nq = math.sqrt(w * w + x * x + y * y + z * z)
        xn, yn = x / nq, y / nq
        r22 = 1.0 - 2.0 * (xn * xn + yn * yn)
        tilt[i, k] = math.acos(max(-1.0, min(1.0, r22)))
        sat[i, k] = saturated[i]
        gnd[i, k] = ground[i]
        for j in range(4):
            qsp[i, k, j] = q_ned[i, j]


def fly_batch(flights: Sequence[Flight]) -> list[dict]:
    """Fly study flights together (all of one duration and rate; any controllers and vehicles).

    Parameters
    ----------
    flights : sequence of Flight

    Returns
    -------
    list of dict
        Per flight, what :func:`~offboard_fxt.flights.single.fly_single` returns.
    """
    from sitl_plant.batch import Fleet

    flights = list(flights)
    if len({(f.duration_s, f.rate_hz) for f in flights}) != 1:
        raise ValueError("fly_batch: the flights must share their duration and rate")
    f0 = flights[0]
    dt = 1.0 / f0.rate_hz
    n_ticks = int(round(f0.duration_s * f0.rate_hz))
    vehs = [study_plant(f) for f in flights]
    afs = [v.airframe for v in vehs]
    n_sub = max(1, int(round(dt / vehs[0].dt_s)))
    fleet = Fleet(vehs, n_ticks=n_ticks, duration_s=f0.duration_s + 1.0)
    batch = BatchStep([study_step(f, af) for f, af in zip(flights, afs, strict=True)])
    n = len(flights)
    rp = PAPER_REFERENCE.as_array()
    yaw = np.full(n, PAPER_REFERENCE.yaw_rad)
    pos, vel, q, rpos, rvel, racc = (np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 4)),
                                     np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)))
    q_ned = np.zeros((n, 4))
    t_log = np.zeros((n, n_ticks))
    err, axis = np.zeros((n, n_ticks, 3)), np.zeros((n, n_ticks, 3))
    thr, thr_n, tilt = np.zeros((n, n_ticks)), np.zeros((n, n_ticks)), np.zeros((n, n_ticks))
    sat, gnd = np.zeros((n, n_ticks), dtype=bool), np.zeros((n, n_ticks), dtype=bool)
    qsp = np.zeros((n, n_ticks, 4))
    for k in range(n_ticks):
        rep = fleet.sample()
        t = fleet.t_s.copy()
        _observe_states(rep, t, rp, pos, vel, q, rpos, rvel, racc)
        batch.update(t, pos, vel, q, rpos, rvel, racc, yaw)
        t_log[:, k] = t
        _record(k, fleet.truth, fleet.ground, rpos, batch.q_wxyz, q_ned, batch.thrust_norm,
                batch.thrust_n, batch.saturated, err, thr, thr_n, axis, tilt, sat, gnd, qsp)
        fleet.set_attitude_targets(q_ned, batch.thrust_norm, batch.valid)
        fleet.advance(n_sub)
    out = []
    for i, af in enumerate(afs):
        log = {"t_s": t_log[i], "err_enu_m": err[i], "thrust_norm": thr[i], "thrust_n": thr_n[i],
               "axis_enu": axis[i], "tilt_rad": tilt[i], "saturated": sat[i], "ground": gnd[i],
               "q_sp_wxyz": qsp[i]}
        assert tuple(log) == LOG_KEYS
        log.update(mass_kg=af.mass_kg, g_m_s2=af.g_m_s2, hover_thrust=af.hover_thrust)
        out.append(log)
    return out
